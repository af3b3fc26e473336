"""Renumber the book's chapters 1 ... 19 in reading order, and its appendices A ... I.

Run once, from the repository root, on a tree that still has the old numbering (1, 1a, 1b, 1c, 2, 3, 4, 5,
5b, 5c, 7, 8, 8b, 9, 10, 12, with chapters 6 and 11 as appendices E and F)::

    python tools/renumber.py [--exclude PATH ...]

It renames the chapter files with ``git mv`` and rewrites, in every tracked text file (except this script,
``tests/test_numbering.py`` and the ``--exclude`` paths), the file names, the ToC, the chapters' and
sections' headings and every cross-reference in prose ("chapter 8b", "section 5b.3", "§1c.5", "chapters
3–5", "ch. 6", ``{doc}`5c <05c_rnd_icm>```). All the rewriting is one pass over the old text, so a
reference is never mapped twice. It refuses to run on a tree that is already renumbered.
``tests/test_numbering.py`` then checks that every reference resolves against the ToC.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BOOK = ROOT / "book"

#: Old chapter number (or page) -> new number, in reading order. Chapters 6 and 11 were appendices already.
CHAPTERS: dict[str, str] = {
    "1": "1",
    "1a": "2",
    "1b": "3",
    "1c": "4",
    "2": "5",
    "3": "6",
    "4": "7",
    "5": "8",
    "5b": "9",
    "5c": "10",
    "7": "12",
    "8": "14",
    "8b": "15",
    "9": "16",
    "10": "17",
    "12": "18",
    "6": "E",
    "11": "F",
}
#: Old file stem -> new file stem. related_work (11), compare_agents (13) and findings (19) were unnumbered
#: pages.
STEMS: dict[str, str] = {
    "01_environments": "01_environments",
    "01a_bandits": "02_bandits",
    "01b_rl_bridge": "03_rl_bridge",
    "01c_toy_exploration": "04_toy_exploration",
    "02_ddpg": "05_ddpg",
    "03_forward_model": "06_forward_model",
    "04_meta_critic": "07_meta_critic",
    "05_gating": "08_gating",
    "05b_landscape": "09_landscape",
    "05c_rnd_icm": "10_rnd_icm",
    "related_work": "11_related_work",
    "07_visual_analysis": "12_visual_analysis",
    "compare_agents": "13_compare_agents",
    "08_mountaincar": "14_mountaincar",
    "08b_mountaincar_gap": "15_mountaincar_gap",
    "09_lunarlander": "16_lunarlander",
    "10_halfcheetah": "17_halfcheetah",
    "12_conclusions": "18_conclusions",
    "findings": "19_findings",
    "06_population": "appendix_e_population",
    "11_scale": "appendix_f_scale",
}
#: The chapters whose sections had no numbers.
UNNUMBERED_SECTIONS = ("02_ddpg", "03_forward_model", "04_meta_critic")
#: The new chapter number of each page that had none.
STEM_CHAPTER = {"related_work": "11", "compare_agents": "13", "findings": "19"}

TOC = """\
# The book in parts. Chapters are py:percent scripts (.py); the pages without code are Markdown (.md).
# book/make_notebooks.py turns only the .py chapters into notebooks.
# The chapters are numbered 1 ... 19 in reading order, their files named by their number; the appendices
# are lettered A ... I (the `title` of each entry, and the headings of appendices E, F and I).
# tests/test_numbering.py checks that every reference of the prose to a chapter, a section or an appendix
# resolves against this table.
format: jb-book
root: preface
parts:
  - caption: Foundations
    chapters:
      - file: 01_environments
      - file: 02_bandits
      - file: 03_rl_bridge
      - file: 04_toy_exploration
      - file: 05_ddpg
      - file: 06_forward_model
      - file: 07_meta_critic
      - file: 08_gating
  - caption: The intrinsic-motivation landscape
    chapters:
      - file: 09_landscape
      - file: 10_rnd_icm
      - file: 11_related_work
  - caption: The paper's results
    chapters:
      - file: 12_visual_analysis
      - file: 13_compare_agents
      - file: 14_mountaincar
      - file: 15_mountaincar_gap
      - file: 16_lunarlander
      - file: 17_halfcheetah
      - file: 18_conclusions
      - file: 19_findings
  - caption: Appendices
    chapters:
      - file: course_map
        title: "A. Course map"
      - file: launch
        title: "B. Running the chapters"
      - file: notation
        title: "C. Notation"
      - file: appendix_settings
        title: "D. Settings and deviations"
      - file: appendix_e_population
        title: "E. Training many agents at once"
      - file: appendix_f_scale
        title: "F. Replicating at scale"
      - file: api
        title: "G. API reference"
      - file: references
        title: "H. References"
      - file: report_to_authors
        title: "I. A report to the authors"
"""

#: Exact phrases whose generic mapping would read wrong (a list of chapters with an appendix in it, a
#: section cited without its chapter, a bare section number, another book's chapters); each is replaced
#: on the old text and kept out of the generic pass (a value equal to its key only protects it).
PHRASES: dict[str, str] = {
    "The appendices (chapters 6 and 11 among them, the engineering)": "The appendices (E and F among them, the engineering)",
    "chapters 6 and 11": "appendices E and F",
    "chapters 5b and 5c, and 5.7 to 9.3": "chapters 9 and 10, and between 5.7 and 9.3",
    "chapter 1c, section 7": "section 4.7",
    "(chapters 6, 7)": "(appendix E, chapter 12)",
    "Chapters 3 (eq. 2-3), 4 (eq. 5) and 5 (eq. 7)": "Chapters 6 (eq. 2-3), 7 (eq. 5) and 8 (eq. 7)",
    "as 8.3 prints": "as 14.3 prints",
    "(9.3 prints": "(16.3 prints",
    "(9.3's per-run sums)": "(16.3's per-run sums)",
    "steps budget of 9.6": "steps budget of 16.6",
    "and 12.2 tests them": "and 18.2 tests them",
    "claim of 12.2": "claim of 18.2",
    "printed in 12.2": "printed in 18.2",
    "test of 12.2": "test of 18.2",
    "Sutton and Barto's section 2.6": "Sutton and Barto's section 2.6",
    "chapters 3–6 {cite:p}`sutton2018`": "chapters 3–6 {cite:p}`sutton2018`",
    "book-review §2.2": "book-review §2.2",
    "**E. Training many agents at once** (chapter 6)": "**E. Training many agents at once**",
    "**F. Replicating at scale** (chapter 11)": "**F. Replicating at scale**",
    "**How we compare agents**": "**13. How we compare agents**",
    "# The book has three parts, as its table of contents shows. The chapters keep their numbers wherever they\n"
    "# stand, so chapters 6 and 11, which are about engineering rather than the paper, are numbered among the\n"
    "# others but placed in the appendices, lettered A to H in the sidebar (chapter 6 is appendix E, chapter 11\n"
    "# appendix F).": "# The book has three parts, as its table of contents shows, numbered 1 to 19 in reading order, and the\n"
    "# appendices A to I: the course's pages, and the engineering that is not the paper's (E and F).",
    "# - **5. Gating** (eq. 7) and the four agents side by side.\n": "# - **8. Gating** (eq. 7) and the four agents side by side.\n"
    "#\n"
    "# **The intrinsic-motivation landscape.**\n"
    "#\n"
    "# - **9. The intrinsic-motivation landscape**: the paper's map of the field, and its neighbours computed on\n"
    "#   the toy world: surprisal, Bayesian surprise, information gain, learning progress, empowerment.\n"
    "# - **10. RND and ICM as agent kinds** of the library, on Mountain Car.\n"
    "# - **11. Related work**: where the paper stands, and what came after it.\n",
}
#: Per-file replacements for what names the old numbering itself (tests and ToC comments).
FILE_PHRASES: dict[str, dict[str, str]] = {
    "tests/test_course.py": {
        '    assert "(chapter 6)" in titled["06_population"] and "(chapter 11)" in titled["11_scale"], \\\n'
        '        "chapters 6 and 11 keep their numbers, which the other chapters cite"\n': '    for stem, letter in (("06_population", "E"), ("11_scale", "F")):\n'
        '        heading = next(line for line in (BOOK / f"{stem}.py").read_text().splitlines()\n'
        '                       if line.startswith("# # "))\n'
        '        assert titled[stem].startswith(f"{letter}. ") and heading.startswith(f"# # {letter}. "), \\\n'
        '            f"appendix {letter}\'s page is headed by its letter: {heading}"\n',
        'if not re.match(r"(0[7-9]|1[0-2])[a-z]?_", source.name):': 'if not re.match(r"1[2-9]_|appendix_f_", source.name):',
        "in the results chapters (7-12)": "in the results chapters (12-19)",
    },
    "book/report_to_authors.py": {"# # A report to the authors": "# # I. A report to the authors"},
}
#: Bare chapter numbers in lists: the preface's "**N. Title**", the course map's "**N, exercise K".
FILE_ITEMS: dict[str, re.Pattern[str]] = {
    "book/preface.py": re.compile(r"(?<=\*\*)(\d{1,2}[abc]?)(?=\. )"),
    "book/course_map.md": re.compile(r"(?<=\*\*)(\d{1,2}[abc]?)(?=, exercise )"),
}

TOKEN = r"(?:\d{1,2}[abc]?(?:\.\d{1,2})?)"
SEP = r"(?:,\s+and\s+|,\s+|\s+and\s+|\s+or\s+|\s*[–-]\s*|\s+to\s+)"
#: A keyword and the list of chapter or section numbers after it. Singular keywords take one number or a
#: range; plural ones (and the tables' "ch.") a list.
PLURAL = re.compile(rf"\b(chapters|Chapters|sections|Sections|ch\.)(\s+)({TOKEN}(?:{SEP}{TOKEN})*)")
SINGULAR = re.compile(rf"(\b(?:chapter|Chapter|section|Section)\s+|§)({TOKEN}(?:\s*[–-]\s*{TOKEN})?)(?![\w.]\d)")
#: A lettered chapter or section number on its own ("5b.3" in a table, "1c's", "in 8b").
BARE = re.compile(r"(?<![\w.§/-])(?<!xercise )(?<!xercises )(1a|1b|1c|5b|5c|8b)((?:\.\d{1,2})?)(?![\w])")
DOC_TITLED = re.compile(r"\{doc\}`([^`<]*?)\s*<([^>`]+)>`")


def map_token(token: str, section_only: bool = False) -> str:
    """One old chapter or section number in the new numbering; unknown numbers stay."""
    chapter, dot, rest = token.partition(".")
    if chapter not in CHAPTERS or (section_only and not dot):
        return token
    return CHAPTERS[chapter] + dot + rest


def is_appendix(token: str) -> bool:
    return token.partition(".")[0] in ("6", "11")


def rewrite_refs(text: str, items: re.Pattern[str] | None = None) -> str:
    """Every chapter and section reference of ``text`` mapped, in one pass over the old text; ``items``
    matches further bare chapter numbers to map (the preface's list)."""
    kept: list[str] = []

    def keep(new: str) -> str:
        kept.append(new)
        return f"\x00{len(kept) - 1}\x00"

    for old, new in sorted(PHRASES.items(), key=lambda item: -len(item[0])):  # the longest first
        if old in text:
            text = text.replace(old, keep(new))
    if items is not None:
        text = items.sub(lambda m: keep(map_token(m.group(1))), text)

    def doc_titled(m: re.Match[str]) -> str:
        title, target = m.group(1), m.group(2)
        return f"{{doc}}`{BARE.sub(lambda b: CHAPTERS[b.group(1)] + b.group(2), title)} <{target}>`"

    def plural(m: re.Match[str]) -> str:
        word, space, items = m.groups()
        parts = re.split(f"({SEP})", items)
        tokens = parts[::2]
        if word == "ch.":
            mapped = [("app. " if is_appendix(t) and len(tokens) == 1 else "") + map_token(t) for t in tokens]
            if len(tokens) == 1 and is_appendix(tokens[0]):
                return mapped[0]
        else:
            appendices = [t for t in tokens if is_appendix(t)]
            if (
                appendices
                and len(appendices) < len(tokens)
                and word in ("chapters", "Chapters")
                and all(re.fullmatch(r",\s+|\s+and\s+|,\s+and\s+", sep) for sep in parts[1::2])
            ):
                chapters = [map_token(t) for t in tokens if not is_appendix(t)]
                letters = [map_token(t) for t in appendices]

                def join(items: list[str]) -> str:
                    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]

                return (
                    f"{word[:-1] if len(chapters) == 1 else word}{space}{join(chapters)} and "
                    f"{'appendix' if len(letters) == 1 else 'appendices'} {join(letters)}"
                )
            if appendices and len(appendices) == len(tokens):
                word = {"chapters": "appendices", "Chapters": "Appendices"}.get(word, word)
            mapped = [map_token(t) for t in tokens]
        parts[::2] = mapped
        return word + space + "".join(parts)

    def singular(m: re.Match[str]) -> str:
        word, items = m.groups()
        parts = re.split(r"(\s*[–-]\s*)", items)
        if word.strip() in ("chapter", "Chapter") and all(is_appendix(t) for t in parts[::2]):
            word = word.replace("chapter", "appendix").replace("Chapter", "Appendix")
        section_only = word.strip() in ("§", "section", "Section")  # "section 7" names no chapter
        parts[::2] = [map_token(t, section_only) for t in parts[::2]]
        return word + "".join(parts)

    text = DOC_TITLED.sub(doc_titled, text)
    # The keyword lists and the bare lettered numbers are found on the old text in one scan, so that no
    # reference is mapped twice.
    combined = re.compile(f"(?P<plural>{PLURAL.pattern})|(?P<singular>{SINGULAR.pattern})|(?P<bare>{BARE.pattern})")

    def any_ref(m: re.Match[str]) -> str:
        whole = m.group(0)
        if m.group("plural"):
            return plural(PLURAL.fullmatch(whole))  # type: ignore[arg-type]
        if m.group("singular"):
            return singular(SINGULAR.fullmatch(whole))  # type: ignore[arg-type]
        bare = BARE.fullmatch(whole)
        assert bare is not None
        return CHAPTERS[bare.group(1)] + bare.group(2)

    text = combined.sub(any_ref, text)
    return re.sub(r"\x00(\d+)\x00", lambda m: kept[int(m.group(1))], text)


#: Old stems that are also English words: renamed only where they name the file (``findings.py``,
#: ``{doc}`findings```, ``file: findings``, ``"findings"``, a key ``findings:``), never in prose.
WORD_STEMS = ("findings",)


def rewrite_stems(text: str) -> str:
    """Every old file stem (``05b_landscape``, ``book/05b_landscape.py``) replaced by its new one."""
    names = sorted((n for n in STEMS if n not in WORD_STEMS), key=len, reverse=True)
    pattern = re.compile(r"(?<![\w-])(" + "|".join(map(re.escape, names)) + r")(?![\w-])")
    text = pattern.sub(lambda m: STEMS[m.group(1)], text)
    for word in WORD_STEMS:
        named = re.compile(
            rf"(?<![\w-]){word}(?=\.py|\.ipynb|\.html)|(?<=\{{doc\}}`){word}(?=`)"
            rf"|(?<=file: ){word}\b|(?<=\"){word}(?=\")|^{word}(?=:)",
            re.M,
        )
        text = named.sub(STEMS[word], text)
    return text


def rewrite_headings(path: Path, text: str) -> str:
    """The title and section headings of a chapter in its new number (``# 5b.`` -> ``# 8.``, ``## 5b.3``)."""
    stem = path.stem
    prefix = "# " if path.suffix == ".py" else ""
    if stem in STEM_CHAPTER:  # a page without a number gets its new one
        return re.sub(rf"^({prefix}# )(?=\S)", rf"\g<1>{STEM_CHAPTER[stem]}. ", text, count=1, flags=re.M)
    old = re.match(r"\d+[abc]?", stem).group(0).lstrip("0")  # type: ignore[union-attr]
    new = CHAPTERS[old]
    if stem in UNNUMBERED_SECTIONS:  # their sections get numbers, as every other chapter's have
        count = iter(range(1, 100))
        text = re.sub(
            r"^# ## (?!\d|Exercises$|Quiz$|Summary$)(?=\S)", lambda m: f"# ## {new}.{next(count)} ", text, flags=re.M
        )
    return re.sub(rf"^({prefix}#+ ){re.escape(old)}(\.\d*)", rf"\g<1>{new}\g<2>", text, flags=re.M)


def tracked_text_files(exclude: set[str]) -> list[Path]:
    listed = subprocess.run(["git", "ls-files"], cwd=ROOT, check=True, capture_output=True, text=True).stdout
    skip = {"tools/renumber.py", "tests/test_numbering.py"} | exclude
    out = []
    for name in listed.split():
        if (
            name in skip
            or not name.endswith((".py", ".md", ".yml", ".yaml", ".cfg", ".toml", ".txt", ".ini", ".bib"))
            and Path(name).name != "Makefile"
        ):
            continue
        if name.startswith("book/results/") and not name.endswith(".md"):
            continue
        out.append(ROOT / name)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--exclude", nargs="*", default=[], help="paths (from the root) to leave unchanged")
    args = parser.parse_args(argv)
    if not (BOOK / "01b_rl_bridge.py").exists():
        print("renumber: book/01b_rl_bridge.py is missing: the tree is renumbered already", file=sys.stderr)
        return 1
    for path in tracked_text_files(set(args.exclude)):
        text = path.read_text()
        new = text
        if (
            path.parent == BOOK
            and path.stem in STEMS
            and path.stem not in ("06_population", "11_scale")
            or path.parent == BOOK
            and path.stem in STEM_CHAPTER
        ):
            new = rewrite_headings(path, new)
        if path.parent == BOOK and path.stem in ("06_population", "11_scale"):
            old = "6" if path.stem == "06_population" else "11"
            new = re.sub(rf"^(# #+ ){old}(\.\d*)", rf"\g<1>{CHAPTERS[old]}\g<2>", new, flags=re.M)
        rel = path.relative_to(ROOT).as_posix()
        for old, repl in FILE_PHRASES.get(rel, {}).items():
            new = new.replace(old, repl)
        new = rewrite_stems(rewrite_refs(new, FILE_ITEMS.get(rel)))
        if rel == "book/_toc.yml":
            new = TOC
        if new != text:
            path.write_text(new)
    for old, new in STEMS.items():
        for suffix in (".py", ".md"):
            if (BOOK / f"{old}{suffix}").exists() and old != new:
                subprocess.run(["git", "mv", f"book/{old}{suffix}", f"book/{new}{suffix}"], cwd=ROOT, check=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
