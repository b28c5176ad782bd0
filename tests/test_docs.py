"""The project's theory document and the citations of it.

Code and documentation cite the project's own ``docs/theory.md`` by section, and
nothing outside the repository (the rule in the README's "How it reads the paper").
These tests read the files as text; they import nothing from tubefold.
"""
from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
THEORY = ROOT / "docs" / "theory.md"

#: Where nothing may cite a file outside the repository.
SHIPPED = ("tubefold", "fmu_src", "examples", "benchmarks", "docs")
#: Strings that name documents outside the repository.
OUTSIDE = ("theory-notes", "theory notes", "shared/docs", "shared/paper")
#: Text files that may cite the theory document by section.
TEXT_SUFFIXES = {".py", ".c", ".h", ".md", ".txt", ".toml", ".cfg", ".sh", ".xml", ".in"}
SKIP_DIRS = {".git", ".venv", "dist", "build", "__pycache__", "node_modules"}

_HEADING = re.compile(r"^#{2,3} §(\d+(?:\.\d+)?) ", re.MULTILINE)
# "theory.md" then, after optional closing backticks, one or more section references
# such as "§3", "§3.2", "§2-§3", "§4, §5", "§9 and §10".
_DOC_NAME = "theory" + ".md"
_CITATION = re.compile(re.escape(_DOC_NAME) + r"`*(?P<refs>(?:\s*(?:,|and|-|–)?\s*§\d+(?:\.\d+)?)*)")
_REF = re.compile(r"§(\d+(?:\.\d+)?)")


def _text_files(top: Path):
    """Text files under ``top`` (a directory or one file), skipping build products."""
    if top.is_file():
        yield top
        return
    for path in sorted(top.rglob("*")):
        if any(part in SKIP_DIRS or part.endswith(".egg-info") for part in path.relative_to(ROOT).parts):
            continue
        if path.is_file() and (path.suffix in TEXT_SUFFIXES or path.parent.name == "bin"):
            yield path


def _sections() -> list[str]:
    return _HEADING.findall(THEORY.read_text(encoding="utf-8"))


def _citations(roots) -> list[tuple[str, int, str]]:
    """(file, line, section) for every section reference after the theory document's name."""
    found = []
    for name in roots:
        top = ROOT / name
        if not top.exists():
            continue
        for path in _text_files(top):
            if path == THEORY:
                continue
            for lineno, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                for m in _CITATION.finditer(line):
                    for ref in _REF.findall(m.group("refs")):
                        found.append((str(path.relative_to(ROOT)), lineno, ref))
    return found


def test_sections_are_numbered_in_order():
    """The top-level sections are §1, §2, ... with no gap or repetition (others cite them
    by number), and each subsection §N.k belongs to a section that exists."""
    sections = _sections()
    top = [s for s in sections if "." not in s]
    assert top == [str(i) for i in range(1, len(top) + 1)], top
    assert len(top) >= 11
    subs = [s for s in sections if "." in s]
    assert len(subs) == len(set(subs)), subs
    assert all(s.split(".")[0] in top for s in subs), subs


@pytest.mark.parametrize("root", SHIPPED)
def test_nothing_cites_a_file_outside_the_repository(root):
    """No file of the package, the FMU sources, the examples, the benchmarks or the docs
    names a document that is not in the repository."""
    hits = []
    top = ROOT / root
    if not top.exists():
        pytest.skip(f"{root}/ is not in this checkout")
    for path in _text_files(top):
        for lineno, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
            low = line.lower()
            hits += [f"{path.relative_to(ROOT)}:{lineno}: {needle!r}" for needle in OUTSIDE if needle in low]
    assert not hits, "cites a file outside the repository (cite docs/theory.md by section):\n" + "\n".join(hits)


def test_every_section_citation_exists():
    """Every "theory.md §N" in the repository names a section of docs/theory.md."""
    sections = set(_sections())
    cited = _citations(["tubefold", "fmu_src", "examples", "benchmarks", "tests", "bin", "docs",
                        "README.md", ".ci"])
    assert cited, "no section citations found: the pattern or the layout changed"
    missing = [f"{f}:{n}: §{ref}" for f, n, ref in cited if ref not in sections]
    assert not missing, "cites sections that docs/theory.md does not have:\n" + "\n".join(missing)


def test_code_cites_the_theory_by_section():
    """In the code, every mention of the theory document names a section."""
    bare = []
    for name in ("tubefold", "fmu_src", "examples", "benchmarks"):
        for path in _text_files(ROOT / name):
            for lineno, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                bare += [f"{path.relative_to(ROOT)}:{lineno}" for m in _CITATION.finditer(line)
                         if not _REF.search(m.group("refs"))]
    assert not bare, "cites docs/theory.md without a section:\n" + "\n".join(bare)


def test_citation_pattern():
    """The citation pattern reads the forms the code uses (and would notice a bad one)."""
    doc = "docs/" + _DOC_NAME
    samples = {f"({doc} §9)": ["9"], f"``{doc} §10``": ["10"], f"{doc} §2-§3:": ["2", "3"],
               f"{doc} §4, §5 and §6.1": ["4", "5", "6.1"], f"see {doc}.": []}
    for text, refs in samples.items():
        got = [r for m in _CITATION.finditer(text) for r in _REF.findall(m.group("refs"))]
        assert got == refs, (text, got)


def test_no_file_names_an_issue_by_number():
    """Issue numbers belong in the tracker and the commit history, not in the tree: no
    text file of the project names one ("issue" or "issues" followed by a number)."""
    pattern = re.compile(r"\bissues?\s+(?:#\s*)?\d", re.IGNORECASE)
    hits = []
    for name in SHIPPED + ("tests", "bin", "README.md", "pyproject.toml", ".ci"):
        top = ROOT / name
        if not top.exists():
            continue
        for path in _text_files(top):
            for lineno, line in enumerate(path.read_text(encoding="utf-8", errors="replace").splitlines(), 1):
                if pattern.search(line):
                    hits.append(f"{path.relative_to(ROOT)}:{lineno}: {line.strip()[:80]}")
    assert not hits, "issue numbers in the tree:\n" + "\n".join(hits)
