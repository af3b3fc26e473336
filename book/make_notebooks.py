"""Generate the chapters' .ipynb files (for nbval) from their py:percent sources.

    python book/make_notebooks.py [OUT_DIR]      # default build/notebooks

The notebooks are build products: written outside book/, never committed.
"""

from __future__ import annotations

import sys
from pathlib import Path

import jupytext
import yaml

BOOK = Path(__file__).resolve().parent


def chapters() -> list[Path]:
    """The chapter sources, in the order of _toc.yml."""
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text())
    names = [toc["root"]]
    for part in [toc] + toc.get("parts", []):
        names += [entry["file"] for entry in part.get("chapters", [])]
    return [BOOK / f"{name}.py" for name in names]


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for source in chapters():
        notebook = jupytext.read(source, fmt="py:percent")
        notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
        jupytext.write(notebook, out / f"{source.stem}.ipynb")
        print(f"{source.relative_to(BOOK.parent)} -> {out / (source.stem + '.ipynb')}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else BOOK.parent / "build" / "notebooks")
