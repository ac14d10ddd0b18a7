"""Round three's rules are frozen at the commit docs/paper-to-code.md names (issue 41): nothing that
decides a verdict has changed since, so the T = 5e6 run is judged by rules fixed before it existed."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: What decides a verdict: the rules, the intervals' arithmetic, the declared populations, the reference shapes.
FROZEN = ("src/guardrl/analysis/claims.py", "src/guardrl/analysis/betting.py",
          "src/guardrl/analysis/populations.py", "bench/calibration_shapes")


def _freeze_commit() -> str:
    text = (ROOT / "docs" / "paper-to-code.md").read_text()
    found = re.search(r"\*\*Frozen at commit `([0-9a-f]{7,40})`\*\*", text)
    assert found, "docs/paper-to-code.md names no freeze commit"
    return found.group(1)


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)


def test_the_rules_are_the_freeze_commits():
    commit = _freeze_commit()
    if _git("rev-parse", "--is-inside-work-tree").returncode != 0:
        pytest.skip("not a git checkout")
    if _git("cat-file", "-e", f"{commit}^{{commit}}").returncode != 0:
        if _git("rev-parse", "--is-shallow-repository").stdout.strip() == "true":
            pytest.skip("a shallow clone lacks the freeze commit")
        pytest.fail(f"the freeze commit {commit} is not in this repository")
    assert _git("merge-base", "--is-ancestor", commit, "HEAD").returncode == 0, f"{commit} is not an ancestor of HEAD"
    diff = _git("diff", "--stat", commit, "--", *FROZEN)
    assert diff.returncode == 0 and diff.stdout == "", (
        f"the rules changed since the freeze commit {commit} (a new round must name its own):\n{diff.stdout}")
    # and the working tree holds no change to them either
    dirty = _git("status", "--porcelain", "--", *FROZEN)
    assert dirty.stdout == "", f"uncommitted changes to the frozen rules:\n{dirty.stdout}"
