"""Every dotted ``minimm.…`` name the documentation writes resolves: in the package's docstrings, and anywhere
in the chapters (``book/*.py``) and the book's pages (``book/*.md``).

A name resolves when its longest prefix that is a module imports and the rest is an attribute of it, one
after another (``minimm.run.records.load_run``, ``minimm.core.motivations.Motivation.reward``). An attribute
that a class declares without a class-level value counts too: a dataclass field without a default, an
annotation, or an attribute its methods set (``self.data = …``). A failure names the file and line of each
name that does not resolve, so that a module renamed or a function moved cannot leave a reader a dead
cross-reference.
"""

from __future__ import annotations

import ast
import importlib
import importlib.util
import inspect
import re
from functools import cache
from pathlib import Path
from typing import Any, Iterator

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: A dotted name of the package, not part of a longer name or path (``x.minimm.a``, ``a/minimm.b``).
NAME = re.compile(r"(?<![\w./-])minimm(?:\.[A-Za-z_]\w*)+")


def docstring_lines(path: Path) -> Iterator[tuple[int, str]]:
    """Each source line (number, text) of the docstrings of a module of the package: the module's, its
    classes' and its functions'."""
    source = path.read_text(encoding="utf-8")
    lines = source.splitlines()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                assert first.end_lineno is not None
                for number in range(first.lineno, first.end_lineno + 1):
                    yield number, lines[number - 1]


def every_line(path: Path) -> Iterator[tuple[int, str]]:
    yield from enumerate(path.read_text(encoding="utf-8").splitlines(), start=1)


def written_names() -> list[tuple[str, str]]:
    """Every dotted name written, with where (``file:line``)."""
    sources = [(p, docstring_lines) for p in sorted((ROOT / "minimm").rglob("*.py"))]
    sources += [(p, every_line) for pattern in ("*.py", "*.md") for p in sorted((ROOT / "book").glob(pattern))]
    found = []
    for path, lines in sources:
        for number, text in lines(path):
            for match in NAME.finditer(text):
                found.append((match.group(), f"{path.relative_to(ROOT)}:{number}"))
    return found


def declares(cls: type, name: str) -> bool:
    """Whether class ``cls`` (or a base) declares ``name`` without a class-level value: a dataclass field, an
    annotation, or an attribute its methods assign on ``self``."""
    for klass in cls.__mro__:
        if name in getattr(klass, "__dataclass_fields__", {}) or name in vars(klass).get("__annotations__", {}):
            return True
        try:
            source = inspect.getsource(klass)
        except (OSError, TypeError):
            continue
        if re.search(rf"\bself\.{name}\b\s*(?::|=[^=]|,[^=\n]*=[^=])", source):
            return True
    return False


@cache
def resolve(name: str) -> str | None:
    """None if ``name`` resolves, else why not."""
    parts = name.split(".")
    module: Any = None
    for k in range(len(parts), 0, -1):
        if parts[k - 1] == "__main__":  # importing it would run the command line: found is enough
            if importlib.util.find_spec(".".join(parts[:k])) is None:
                continue
            return None if k == len(parts) else f"{'.'.join(parts[:k])} is not imported to be read"
        try:
            module = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        break
    if module is None:
        return "no such module"
    value = module
    for i in range(k, len(parts)):
        attr = parts[i]
        if hasattr(value, attr):
            value = getattr(value, attr)
        elif isinstance(value, type) and declares(value, attr) and i == len(parts) - 1:
            return None
        else:
            return f"{'.'.join(parts[:i])} has no {attr!r}"
    return None


def test_the_documentation_writes_names():
    names = {name for name, _ in written_names()}
    assert len(names) > 100 and {"minimm.run.records.load_experiment", "minimm.kinds.agent_kinds"} <= names


def test_every_dotted_name_resolves():
    unresolved = [f"{where}: {name} ({why})" for name, where in written_names() if (why := resolve(name))]
    assert not unresolved, "names that do not resolve:\n" + "\n".join(unresolved)


@pytest.mark.parametrize(
    "name, why",
    [
        ("minimm.run.records.load_run", None),
        ("minimm.__main__", None),  # found, not imported (it would run the command line)
        ("minimm.core.motivations.Motivation.reward", None),
        ("minimm.config.Config.seed", None),  # a dataclass field
        ("minimm.core.replay.ReplayBuffer.data", None),  # set in __init__
        ("minimm.run.records.load_everything", "minimm.run.records has no 'load_everything'"),
        ("minimm.nowhere.thing", "minimm has no 'nowhere'"),
        ("minimm.core.replay.ReplayBuffer.data.shape", "minimm.core.replay.ReplayBuffer has no 'data'"),
    ],
)
def test_a_name_resolves_or_says_why_not(name, why):
    assert resolve(name) == why


def test_names_are_found_in_docstrings_only_and_with_their_lines(tmp_path):
    module = tmp_path / "m.py"
    module.write_text(
        '"""See :func:`minimm.a.b`."""\n\n# minimm.c.d is a comment\n\n\ndef f():\n    """\n    ~minimm.e.f\n    """\n'
    )
    assert [(n, text.strip()) for n, text in docstring_lines(module)] == [
        (1, '"""See :func:`minimm.a.b`."""'),
        (7, '"""'),
        (8, "~minimm.e.f"),
        (9, '"""'),
    ]
    assert [m.group() for m in NAME.finditer("see minimm.x.y, ~minimm.z and a/minimm.w or minimm.")] == [
        "minimm.x.y",
        "minimm.z",
    ]
