"""scripts/moved_verdicts.py: the verdicts that moved between two publications of a claims table."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
spec = importlib.util.spec_from_file_location("moved_verdicts", ROOT / "scripts" / "moved_verdicts.py")
moved_verdicts = importlib.util.module_from_spec(spec)
spec.loader.exec_module(moved_verdicts)


def _table(**verdicts: str) -> pd.DataFrame:
    return pd.DataFrame([{"variant": v, "id": "F2a", "verdict": verdict, "value": 8.5, "ci_low": 5.1, "ci_high": 9.4,
                          "interval": "boot-t"} for v, verdict in verdicts.items()])


def test_only_the_rows_whose_verdict_moved_are_listed_with_both_cells():
    old = _table(base="inconclusive", t30k="not reproduced", t60k="not computed")
    new = _table(base="reproduced", t30k="not reproduced", t60k="not computed").assign(interval="betting", ci_low=5.3)
    table, compared = moved_verdicts.moved(old, new)
    assert compared == 2  # a rule neither table computed is not compared
    assert list(table["variant"]) == ["base"]
    assert table.loc[0, "old"] == "inconclusive, 8.5 [5.1, 9.4] boot-t"
    assert table.loc[0, "new"] == "reproduced, 8.5 [5.3, 9.4] betting"


def test_a_table_is_read_from_a_commit_and_a_bad_revision_is_named(tmp_path):
    path = "docs/figures/budget_sweep.csv"
    head = moved_verdicts.read_table(f"HEAD:{path}")
    assert list(head.columns) == list(pd.read_csv(ROOT / path).columns)
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "moved_verdicts.py"), f"no-such-rev:{path}",
                          str(ROOT / path)], capture_output=True, text=True, timeout=60)
    assert res.returncode != 0 and "no-such-rev" in res.stderr
