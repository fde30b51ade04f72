"""The documentation states the present and stands alone.

* README.md is a front page: at most 150 lines, and its first two ```sh blocks (set up and run
  the main job; set up and run the tests) are one line each, so they can be pasted as they are.
* No tracked file carries issue-tracker history ("issue" followed by a number): history
  belongs to git.
* Every repository path written in backticks in README.md and docs/*.md (inline code or fenced
  blocks, e.g. `fleet/report.py`, `missions/plans/paper_helix_fleet.yaml`) exists in the
  repository. A path counts as one when it starts with a top-level entry of the repository;
  globs, placeholders and `runs/` outputs are not checked.
"""
from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
README_MAX_LINES = 150
HISTORY = re.compile(r"\bissues? #?\d+", re.IGNORECASE)
FENCE = re.compile(r"^```[^\n]*\n(.*?)^```", re.MULTILINE | re.DOTALL)
INLINE = re.compile(r"`([^`\n]+)`")
TOKEN = re.compile(r"[A-Za-z0-9_.\-/]+")
GLOB_CHARS = set("*?[]{}<>")


def _tracked() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    return [p for p in out.decode().split("\0") if p]


def _docs() -> list[Path]:
    return [README, *sorted((ROOT / "docs").glob("*.md"))]


def _sh_blocks(text: str) -> list[str]:
    return [m.group(1) for m in re.finditer(r"^```sh\n(.*?)^```", text, re.MULTILINE | re.DOTALL)]


def test_readme_is_a_front_page():
    text = README.read_text(encoding="utf-8")
    n = len(text.splitlines())
    assert n <= README_MAX_LINES, f"README.md has {n} lines (at most {README_MAX_LINES}): move long material to docs/"
    blocks = _sh_blocks(text)
    assert len(blocks) >= 2, "README.md needs its two ```sh blocks: the main job and the tests"
    for which, block in zip(("main job", "tests"), blocks[:2]):
        lines = [line for line in block.splitlines() if line.strip()]
        assert len(lines) == 1, f"README.md's {which} block must be one line, has {len(lines)}: {block!r}"


def test_readme_commands_are_the_ci_commands():
    """The tests block is what .ci/run runs; the main-job block runs the main job script."""
    main, tests = (b.strip() for b in _sh_blocks(README.read_text(encoding="utf-8"))[:2])
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert tests in ci, f"README's test command is not .ci/run's: {tests!r}"
    assert main.endswith("bash missions/fly_paper_mission.sh"), main
    assert (ROOT / "missions" / "fly_paper_mission.sh").is_file()


def test_no_tracked_file_carries_issue_numbers():
    hits = []
    for rel in _tracked():
        path = ROOT / rel
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, FileNotFoundError, IsADirectoryError):
            continue  # binary files; a path deleted in the work tree
        for k, line in enumerate(text.splitlines(), 1):
            if HISTORY.search(line):
                hits.append(f"{rel}:{k}: {line.strip()[:100]}")
    assert not hits, "history belongs to git; state the present instead:\n" + "\n".join(hits)


def _paths_in(text: str, tops: set[str]) -> set[str]:
    spans = [m.group(1) for m in FENCE.finditer(text)]
    rest = FENCE.sub("", text)
    spans += [m.group(1) for m in INLINE.finditer(rest)]
    found = set()
    for span in spans:
        for raw in span.split():
            if GLOB_CHARS & set(raw) or "$" in raw or "..." in raw:
                continue
            m = TOKEN.match(raw.strip("'\"(),;:"))
            if not m:
                continue
            tok = m.group(0).rstrip(".,;:")
            head = tok.split("/", 1)[0]
            if head not in tops or head == "runs":
                continue
            found.add(tok)
    return found


def test_every_repo_path_in_the_docs_exists():
    tracked = _tracked()
    tops = {p.split("/", 1)[0] for p in tracked}
    missing = []
    for doc in _docs():
        for tok in sorted(_paths_in(doc.read_text(encoding="utf-8"), tops)):
            if not (ROOT / tok).exists():
                missing.append(f"{doc.relative_to(ROOT)}: `{tok}`")
    assert not missing, "paths named in the docs that the repository does not have:\n" + "\n".join(missing)
