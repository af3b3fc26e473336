"""The documentation stands on its own: every file the README and the chapters refer to is in the repository,
nothing refers to notes kept outside it, the chapter sources carry no control characters, and the prose is
documentation, not a journal of how the project was made."""

import fnmatch
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BOOK = ROOT / "book"

# The sources a reader reads: the README and every chapter source (py:percent scripts and markdown pages).
DOC_SOURCES = sorted([ROOT / "README.md", *BOOK.glob("*.py"), *BOOK.glob("*.md")])

# Notes that live outside the repository: no file of the project may send a reader to them. The names are
# assembled so that this file does not name them itself.
OUTSIDE = re.compile(
    r"\b(?:" + "REPLICA" + "TION|" + "PERFOR" + "MANCE" + r")\b|\b" + "STY" + r"LE\.md\b|" + re.escape("../" + "shared")
)

# Journal wording: a history of the sittings that made the project, or of the people at the machine. The
# word "session" alone stays allowed (experiment.json records each run of `minimm replicate` as a session,
# and a course map plans 90-minute sessions); an ordinal or "this"/"that" before it is a journal's.
JOURNAL = re.compile(
    r"\b(?:first|second|third|fourth|fifth|sixth|seventh|eighth|ninth|tenth|this|that|an earlier|a later)"
    r" session\b|\bsessions of this project\b|\bengineers?\b|\bwhen this (?:chapter|page|section) was written\b",
    re.IGNORECASE,
)

# A path inside the repository, named from its top-level folder: `book/results/mountaincar`,
# benchmarks/README.md. Not preceded by a word character, a dot or a slash (so URLs and absolute paths such
# as /shared/path/minimm/... are not read as repository paths).
REPO_PATH = re.compile(r"(?<![\w./~:@$-])((?:book|minimm|tests|benchmarks|\.ci)/[\w./*<>…{}-]*)")
# A markdown link or image, [text](target), and MyST's {doc} role: {doc}`target` or {doc}`text <target>`.
MD_LINK = re.compile(r"!?\[[^\]]{0,300}\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
DOC_ROLE = re.compile(r"\{doc\}`(?:[^`<]*<([^`>]+)>|([^`]+))`")
CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f]")  # everything below a space but the newline, and DEL
PLACEHOLDER = re.compile(r"^(?:[A-Z]{2,}(?:_[a-z]+)?)$")  # ENV, DIR, NAME, NN_name: stand for any name
KNOWN_UPPER = {"README", "CONTRIBUTING", "LICENSE", "CHANGELOG"}


def rel(path: Path) -> str:
    return str(path.relative_to(ROOT))


def markdown_text(path: Path) -> str:
    """The prose of a source: a markdown file whole; of a py:percent chapter, its markdown cells with the
    comment marks removed. Fenced code blocks and inline code are dropped (code is not a link)."""
    text = path.read_text(encoding="utf-8")
    if path.suffix == ".py":
        cells, inside = [], False
        for line in text.splitlines():
            if line.startswith("# %%"):
                inside = "[markdown]" in line
            elif inside:
                cells.append(line[2:] if line.startswith("# ") else line.lstrip("#"))
        text = "\n".join(cells)
    text = re.sub(r"^(```|~~~).*?^\1", "", text, flags=re.MULTILINE | re.DOTALL)
    return re.sub(r"``[^`]+``|`[^`\n]+`", "", text)


def ignored_patterns() -> list[str]:
    gitignore = ROOT / ".gitignore"
    lines = gitignore.read_text().splitlines() if gitignore.exists() else []
    return [line.strip() for line in lines if line.strip() and not line.startswith("#")]


def generated(path: str, patterns: list[str]) -> bool:
    """True if the repository ignores ``path`` as a build output (.gitignore): it is made, not committed."""
    parts = path.strip("/").split("/")
    for pattern in patterns:
        bare = pattern.strip("/")
        if "/" in bare:  # anchored at the root: book/_build/
            if path.strip("/") == bare or path.strip("/").startswith(bare + "/"):
                return True
        elif any(fnmatch.fnmatch(part, bare) for part in parts):
            return True
    return False


def exists(path: str, base: Path) -> bool:
    """Whether ``path`` (relative to ``base``) names something in the checkout. A placeholder segment (ENV,
    NAME, <env>, …, *) stands for any name, so `book/results/ENV/animation` needs one such folder."""
    segments = []
    for segment in path.strip("/").split("/"):
        stem, dot, suffix = segment.partition(".")
        if any(c in segment for c in "<>…*{}"):
            segments.append(re.sub(r"<[^>]*>|\{[^}]*\}|…|\*+", "*", segment))
        elif PLACEHOLDER.match(stem) and stem not in KNOWN_UPPER:
            segments.append("*" + dot + suffix)
        else:
            segments.append(segment)
    pattern = "/".join(s for s in segments if s)
    if not pattern or pattern == "*":
        return True
    return any(True for _ in base.glob(pattern)) if "*" in pattern else (base / pattern).exists()


def references(path: Path) -> list[tuple[str, Path]]:
    """Every file ``path`` refers to, with the folder it is relative to."""
    found: list[tuple[str, Path]] = []
    for m in REPO_PATH.finditer(path.read_text(encoding="utf-8")):
        found.append((m.group(1).rstrip(".,:;"), ROOT))
    prose = markdown_text(path)
    for m in MD_LINK.finditer(prose):
        target = m.group(1).split("#")[0].split("?")[0]
        if target and not re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):  # not http:, mailto:, ...
            found.append((target, ROOT if target.startswith("/") else path.parent))
    for m in DOC_ROLE.finditer(path.read_text(encoding="utf-8")):
        found.append((((m.group(1) or m.group(2)).strip()).lstrip("/") + ".*", BOOK))
    return found


def control_characters(text: str) -> list[str]:
    """Each control character of ``text`` as 'line N: char' (a tab counts: the chapters indent with spaces)."""
    return [f"line {text.count(chr(10), 0, m.start()) + 1}: {m.group()!r}" for m in CONTROL.finditer(text)]


@pytest.mark.parametrize("path", DOC_SOURCES, ids=rel)
def test_every_file_referred_to_is_in_the_repository(path):
    patterns = ignored_patterns()
    missing = sorted(
        {
            target
            for target, base in references(path)
            if not exists(target, base) and not generated(os.path.relpath(base / target, ROOT), patterns)
        }
    )
    assert not missing, f"{rel(path)} refers to files that are not in the repository: {missing}"


@pytest.mark.parametrize("path", DOC_SOURCES, ids=rel)
def test_no_reference_to_notes_outside_the_repository(path):
    hits = [
        f"line {n}: {line.strip()[:100]}"
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if OUTSIDE.search(line)
    ]
    assert not hits, f"{rel(path)} refers to notes outside the repository:\n" + "\n".join(hits)


def test_no_file_of_the_project_refers_outside_it():
    sources = [
        ROOT / "README.md",
        *BOOK.glob("*.py"),
        *BOOK.glob("*.md"),
        *BOOK.glob("*.yml"),
        *(ROOT / "minimm").glob("*.py"),
        *(ROOT / "benchmarks").glob("*"),
        *(ROOT / "tests").glob("*.py"),
        *BOOK.glob("results/**/experiment.json"),
        *BOOK.glob("results/**/README.md"),
    ]
    hits = [
        f"{rel(p)}:{n}"
        for p in sources
        if p.is_file() and p != Path(__file__).resolve()
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        if OUTSIDE.search(line)
    ]
    assert not hits, f"references to notes outside the repository: {hits}"


@pytest.mark.parametrize("path", sorted([*BOOK.glob("*.py"), *BOOK.glob("*.md")]), ids=rel)
def test_chapter_sources_carry_no_control_characters(path):
    # A "\t", "\r" or "\a" in a non-raw Python string turns LaTeX's \tanh, \rvert or \approx into a tab, a
    # carriage return or a bell: read as bytes, so that a carriage return is not taken for a line end.
    hits = control_characters(path.read_bytes().decode("utf-8"))
    assert not hits, f"{rel(path)} carries control characters: {hits}"


def test_documentation_is_no_journal():
    sources = [
        ROOT / "README.md",
        *BOOK.glob("*.py"),
        *BOOK.glob("*.md"),
        *(ROOT / "minimm").glob("*.py"),
        *(ROOT / "benchmarks").glob("*"),
        *BOOK.glob("results/**/experiment.json"),
        *BOOK.glob("results/**/README.md"),
    ]
    teaching = {BOOK / "course_map.md"}  # a course map's sessions are the course's, not the project's history
    hits = [
        f"{rel(p)}:{n}: {m.group()!r}"
        for p in sources
        if p.is_file() and p not in teaching
        for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
        for m in JOURNAL.finditer(line)
    ]
    assert not hits, "journal wording (a history of how the project was made) in the documentation:\n" + "\n".join(hits)


# The checks themselves, on hand-made text: they must catch what they are for and leave URLs and code alone.


def test_the_checks_tell_references_from_urls_and_code(tmp_path):
    page = tmp_path / "page.md"
    page.write_text(
        "See [the settings](appendix_settings.md), [missing](nowhere.md), [web](https://x.org/a.md),\n"
        "[anchor](#top), `book/results/ENV/animation`, benchmarks/README.md, book/no_such_file.py,\n"
        "/shared/path/minimm/halfcheetah and https://github.com/o/r/tests/x.py.\n"
        "```python\nfns[0](x)\n```\nand `a[i](y)` inline.\n"
    )
    (tmp_path / "appendix_settings.md").write_text("# Settings\n")
    targets = {t for t, _ in references(page)}
    assert targets == {
        "appendix_settings.md",
        "nowhere.md",
        "book/results/ENV/animation",
        "benchmarks/README.md",
        "book/no_such_file.py",
    }
    missing = {t for t, base in references(page) if not exists(t, base)}
    assert missing == {"nowhere.md", "book/no_such_file.py"}


def test_the_checks_catch_outside_notes_journal_wording_and_chapter_cells(tmp_path):
    assert OUTSIDE.search("as " + "REPLICA" + "TION.md records") and OUTSIDE.search("(REPLICA" + "TION §2)")
    assert OUTSIDE.search("the same, REPLICA" + "TION") and OUTSIDE.search("see STY" + "LE.md")
    assert not OUTSIDE.search("a replication's settings") and not OUTSIDE.search("matplotlib's style")
    assert OUTSIDE.search("see ../" + "shared/paper") and not OUTSIDE.search("--out /shared/path/minimm")
    assert JOURNAL.search("the fifth session's runs") and JOURNAL.search("another engineer's test suite")
    assert not JOURNAL.search("a 90-minute session") and not JOURNAL.search("each session in experiment.json")
    chapter = tmp_path / "ch.py"
    chapter.write_text("# %% [markdown]\n# Read [this](gone.md).\n\n# %%\nx = fns[0](y)  # [not](a_link.md)\n")
    assert [t for t, _ in references(chapter)] == ["gone.md"]
    written_from_a_plain_string = "$\\lvert e - \tilde e\rvert$, $\tanh(e) \approx e$\n"  # "\t", "\r", "\a"
    found = [hit.split(": ")[1] for hit in control_characters(written_from_a_plain_string)]
    assert found == ["'\\t'", "'\\r'", "'\\t'", "'\\x07'"]
    assert control_characters(r"$\lvert e - \tilde e\rvert$, $\tanh(e) \approx e$" + "\n") == []
