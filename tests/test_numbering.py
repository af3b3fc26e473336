"""The book is numbered as a book: chapters 1 ... N in the order of ``book/_toc.yml``, each file named by
its number, the appendices lettered A ... in order, and every "chapter N", "section N.M", "§N.M",
"appendix X" and "ch. N" of the prose (the chapters, the pages, the README, the library's docstrings)
naming a chapter, section or appendix that the table of contents has."""

from __future__ import annotations

import re
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "book"

#: Citations of other texts, which name their own chapters and sections (removed before the scan).
EXTERNAL = ("Sutton and Barto's section", "chapters 3–6 {cite:p}`sutton2018`", "book-review §")

TOKEN = r"(?:\d{1,2}[a-z]?|[A-Z])(?:\.\d{1,2})?"
SEP = r"(?:,\s+and\s+|,\s+|\s+and\s+|\s+or\s+|\s*[–-]\s*|\s+to\s+)"
#: A keyword and the list of numbers after it. "§" is followed by a section, never a bare number.
REFERENCE = re.compile(
    rf"\b(?P<word>chapters?|Chapters?|sections?|Sections?|appendix|Appendix|appendices|Appendices|ch\.|app\.)\s+"
    rf"(?P<items>{TOKEN}(?:{SEP}{TOKEN})*)(?!\w|\.\d)"
    rf"|§(?P<section>(?:\d{{1,2}}[a-z]?|[A-Z])\.\d{{1,2}})"
)
#: A lettered chapter or section number on its own: "5b.3", "1c's", "in 8b" (the old numbering's lettered
#: chapters, and any lettered section; "Fig. 3b" and "exercise 2a" are not chapters).
LETTERED = re.compile(
    r"(?<![\w.§/-])(?<!xercise )(?<!xercises )(?:(?:1b|1c|5b|5c|8b)(?:\.\d{1,2})?|\d{1,2}[a-z]\.\d{1,2})(?![\w-]|\.\d)"
)


@dataclass
class Contents:
    """The book's numbering as its table of contents and headings give it."""

    chapters: dict[str, str] = field(default_factory=dict)  # "8" -> "08_landscape"; "E" -> the appendix's file
    sections: dict[str, set[str]] = field(default_factory=dict)  # "8" -> {"1", "2", ...}


def toc_entries() -> list[tuple[str, dict]]:
    """(part caption, entry) of every ToC entry, in order."""
    toc = yaml.safe_load((BOOK / "_toc.yml").read_text())
    return [(part["caption"], entry) for part in toc["parts"] for entry in part["chapters"]]


def source(stem: str) -> Path:
    return next(p for p in (BOOK / f"{stem}.py", BOOK / f"{stem}.md") if p.exists())


def headings(path: Path) -> list[str]:
    """The Markdown headings of a chapter or page, without their ``#`` marks, with their level."""
    out = []
    for line in path.read_text().splitlines():
        text = line[2:] if path.suffix == ".py" and line.startswith("# ") else line if path.suffix == ".md" else ""
        m = re.match(r"(#+) (.*)", text)
        if m:
            out.append(f"{len(m.group(1))} {m.group(2)}")
    return out


def contents() -> Contents:
    """The chapters (by number) and appendices (by letter) of the ToC, and the numbered sections of each."""
    found = Contents()
    for caption, entry in toc_entries():
        stem = entry["file"]
        heads = headings(source(stem))
        title = entry.get("title") or heads[0][2:]
        m = re.match(r"([0-9]+|[A-I])\. ", title if caption == "Appendices" else heads[0][2:])
        if not m:
            continue
        label = m.group(1)
        found.chapters[label] = stem
        found.sections[label] = {
            h.split()[1].split(".", 1)[1] for h in heads if re.match(rf"2 {re.escape(label)}\.\d+ ", h)
        }
    return found


def dangling(text: str, book: Contents) -> list[tuple[int, str]]:
    """(offset, reference) of every reference of ``text`` that names no chapter, section or appendix of
    ``book``. A reference may run over a line break and a comment's ``#``."""
    text = re.sub(r"\n[ \t]*#*", lambda m: " " * len(m.group(0)), text)  # offsets kept
    for phrase in EXTERNAL:
        text = re.sub(re.escape(phrase) + r"\s*\S+", lambda m: " " * len(m.group(0)), text)
    bad = []
    references = list(REFERENCE.finditer(text))
    bad += [
        (m.start(), m.group(0))
        for m in LETTERED.finditer(text)
        if not any(r.start() <= m.start() < r.end() for r in references)
    ]
    for m in references:
        if m.group("section"):
            tokens, kind = [m.group("section")], "section"
        else:
            word = m.group("word").lower()
            kind = (
                "section"
                if word.startswith("section")
                else "appendix"
                if word.startswith(("app", "appendi"))
                else "chapter"
            )
            tokens = re.split(SEP, m.group("items"))
        for token in tokens:
            chapter, dot, section = token.partition(".")
            if chapter not in book.chapters:
                bad.append((m.start(), m.group(0)))
            elif kind == "appendix" and not chapter.isalpha() or kind == "chapter" and chapter.isalpha():
                bad.append((m.start(), m.group(0)))  # "appendix 3" or "chapter E"
            elif kind == "section" and not dot:
                continue  # "section 7" with no chapter: left to the reader
            elif dot and section not in book.sections[chapter]:
                bad.append((m.start(), m.group(0)))
    return sorted(bad)


def prose_files() -> list[Path]:
    """The tracked chapters, pages, READMEs and library sources."""
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    keep = []
    for name in listed.split():
        if (
            name.startswith(("book/", "minimm/", "benchmarks/"))
            and name.endswith((".py", ".md", ".yml"))
            or name == "README.md"
        ):
            keep.append(ROOT / name)
    return keep


# ---------------------------------------------------------------------------------------------------------


def test_chapters_are_numbered_in_reading_order_with_matching_file_names():
    numbered = [(caption, entry) for caption, entry in toc_entries() if caption != "Appendices"]
    for k, (_, entry) in enumerate(numbered, start=1):
        stem = entry["file"]
        assert stem.startswith(f"{k:02d}_") and not re.match(r"\d+[a-z]_", stem), (
            f"the ToC's chapter {k} is {stem}: its file must be named {k:02d}_..."
        )
        title = headings(source(stem))[0]
        assert title.startswith(f"1 {k}. "), f"{stem} must be headed '{k}. ...': {title[2:]}"
    assert not [p.name for p in BOOK.glob("[0-9][0-9][a-z]_*")], "a chapter file still has a letter suffix"


def test_appendices_are_lettered_and_their_pages_headed_by_their_letter():
    appendices = [entry for caption, entry in toc_entries() if caption == "Appendices"]
    for k, entry in enumerate(appendices):
        letter = chr(ord("A") + k)
        assert entry["title"].startswith(f"{letter}. "), f"appendix {letter}: {entry['title']}"
        if source(entry["file"]).suffix == ".py":
            title = headings(source(entry["file"]))[0]
            assert title.startswith(f"1 {letter}. "), f"{entry['file']} must be headed '{letter}. ...'"
            assert not re.match(r"\d", entry["file"]), f"an appendix's file is named like a chapter: {entry['file']}"


def test_the_contents_have_every_chapter_and_its_sections():
    book = contents()
    assert [book.chapters[str(k)] for k in (1, 2, 9, 18)] == [
        "01_environments",
        "02_bandits",
        "09_landscape",
        "18_conclusions",
    ]
    assert book.chapters["E"] == "appendix_e_population"
    assert {"1", "11"} <= book.sections["14"] and "12" not in book.sections["14"]
    assert book.chapters["I"] == "report_to_authors"


@pytest.mark.parametrize(
    ("text", "bad"),
    [
        ("as chapter 8b shows", ["8b"]),
        ("section 5b.3, then §1c.5", ["5b.3", "1c.5"]),
        ("chapters 3 and 20", ["chapters 3 and 20"]),
        ("section 14.12 and section 14.11", ["section 14.12"]),
        ("§14.12", ["§14.12"]),
        ("chapter E", ["chapter E"]),
        ("appendix J", ["appendix J"]),
        ("sections 14.9–14.11, chapter 17, appendix E, section E.3, ch. 4, §4.5", []),
        ("Sutton and Barto's section 2.6, exercise 5b, H1b, the paper's §II, 0x1b", []),
    ],
)
def test_a_dangling_reference_is_found(text, bad):
    found = [ref for _, ref in dangling(text, contents())]
    assert len(found) == len(bad) and all(b in f for b, f in zip(bad, found, strict=True)), found


def test_every_reference_in_the_prose_resolves():
    book = contents()
    problems = []
    for path in prose_files():
        text = path.read_text()
        problems += [
            f"{path.relative_to(ROOT)}:{text.count(chr(10), 0, at) + 1}: {ref!r}" for at, ref in dangling(text, book)
        ]
    assert not problems, "references that name no chapter, section or appendix of the ToC:\n" + "\n".join(problems)
