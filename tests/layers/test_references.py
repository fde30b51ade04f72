"""Every reference in the repo points inside the repo.

A user clones the repository alone, so no tracked file may send the reader to a document that
is not in it, and every section citation ``docs/<name>.md §n`` must name a numbered heading
(``## 4. Title`` or ``### 4.2 Title``) that exists in that document. The files checked are the
ones git tracks when the test runs; binary files are skipped.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
THIS = Path(__file__).resolve().relative_to(REPO).as_posix()

#: names of documents that live outside the repository, and the short form (the word spec, a space, a section sign) of the
#: outside equations document (matched case-sensitively, so the repo's own docs/protocols.md is not
#: mistaken for PROTOCOLS.md)
#: (spelled in pieces, so that this file names none of them itself)
SPEC, SHORT, DESIGN = "controller" + "-spec", "spec" + " §", "DESIGN" + ".md"
OUTSIDE = (SPEC, SHORT, "PROTOCOLS" + ".md", "STYLE" + ".md", DESIGN, ".." + "/shared")

#: a citation run: "docs/controller.md §4", "docs/controller.md §8.2–§8.3", "docs/protocols.md §4, §5"
CITATION = re.compile(r"docs/([A-Za-z0-9_-]+)\.md\s+(§\d+(?:\.\d+)*(?:\s*(?:,|–|-|/|and)\s*§\d+(?:\.\d+)*)*)")
SECTION = re.compile(r"§(\d+(?:\.\d+)*)")
#: a numbered heading: "## 4. Title", "### 4.2 Title"
HEADING = re.compile(r"^#{1,6}\s+(\d+(?:\.\d+)*)\.?\s+\S", re.MULTILINE)


def tracked_texts() -> dict[str, str]:
    """Path (repo-relative, posix) -> text of every tracked text file except this test."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as err:
        pytest.skip(f"git ls-files unavailable: {err}")
    texts = {}
    for name in out.decode().split("\0"):
        if not name or name == THIS:
            continue
        path = REPO / name
        if not path.is_file():
            continue  # deleted in the work tree, not yet in the index
        raw = path.read_bytes()
        if b"\0" in raw:
            continue
        try:
            texts[name] = raw.decode("utf-8")
        except UnicodeDecodeError:
            continue
    return texts


def section_numbers(text: str) -> set[str]:
    """The section numbers of a document's numbered headings."""
    return set(HEADING.findall(text))


def outside_references(texts: dict[str, str]) -> list[str]:
    """'path:line: name' for every mention of a document outside the repo."""
    found = []
    for name, text in sorted(texts.items()):
        for lineno, line in enumerate(text.splitlines(), 1):
            found += [f"{name}:{lineno}: {word}" for word in OUTSIDE if word in line]
    return found


def broken_citations(texts: dict[str, str]) -> list[str]:
    """'path:line: docs/x.md §n (reason)' for every citation of a missing doc or section."""
    sections = {name: section_numbers(text) for name, text in texts.items() if name.startswith("docs/")}
    found = []
    for name, text in sorted(texts.items()):
        for lineno, line in enumerate(text.splitlines(), 1):
            for m in CITATION.finditer(line):
                doc = f"docs/{m.group(1)}.md"
                if doc not in sections:
                    found.append(f"{name}:{lineno}: {doc} (no such tracked document)")
                    continue
                for sec in SECTION.findall(m.group(2)):
                    if sec not in sections[doc]:
                        found.append(f"{name}:{lineno}: {doc} §{sec} (no such section)")
    return found


def test_the_parsers_on_examples():
    doc = "# Title\n\n## 4. Attitude\n\n### 4.2 Step two\n\n## 10. Mixer\n"
    assert section_numbers(doc) == {"4", "4.2", "10"}
    texts = {"docs/x.md": doc,
             "a.py": "see docs/x.md §4.2 and docs/x.md §10, §4; docs/x.md §4.3; docs/y.md §1\n",
             "b.yaml": f"# from {SPEC} §2 and {DESIGN}\n", "c.md": f"as {SHORT}9 says\n"}
    assert broken_citations(texts) == ["a.py:1: docs/x.md §4.3 (no such section)",
                                       "a.py:1: docs/y.md (no such tracked document)"]
    assert outside_references(texts) == [f"b.yaml:1: {SPEC}", f"b.yaml:1: {SHORT}", f"b.yaml:1: {DESIGN}",
                                         f"c.md:1: {SHORT}"]


def test_no_tracked_file_mentions_a_document_outside_the_repo():
    found = outside_references(tracked_texts())
    assert not found, "references to documents that are not in the repo:\n" + "\n".join(found)


def test_every_section_citation_names_an_existing_heading():
    found = broken_citations(tracked_texts())
    assert not found, "citations of missing documents or sections:\n" + "\n".join(found)


def test_numbered_headings_are_unique_in_each_doc():
    dupes = []
    for name, text in sorted(tracked_texts().items()):
        if name.startswith("docs/") and name.endswith(".md"):
            numbers = HEADING.findall(text)
            dupes += [f"{name}: §{n}" for n in sorted(set(numbers)) if numbers.count(n) > 1]
    assert not dupes, "section numbers used twice:\n" + "\n".join(dupes)
