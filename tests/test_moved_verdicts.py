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


def test_an_along_run_table_is_matched_step_by_step():
    rows = lambda *verdicts: pd.DataFrame([{"step": s, "id": "F2a", "verdict": v, "value": 8.5, "ci_low": 5.1,  # noqa: E731
                                            "ci_high": 9.4, "interval": "boot-t"} for s, v in zip((12000, 24000), verdicts)])
    table, compared = moved_verdicts.moved(rows("inconclusive", "reproduced"), rows("reproduced", "reproduced"))
    assert compared == 2 and list(table["step"]) == [12000] and list(table.columns) == ["step", "id", "old", "new"]


def test_a_table_is_read_from_a_commit_and_a_bad_revision_is_named(tmp_path):
    path = "docs/figures/budget_sweep.csv"
    head = moved_verdicts.read_table(f"HEAD:{path}")
    assert list(head.columns) == list(pd.read_csv(ROOT / path).columns)
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "moved_verdicts.py"), f"no-such-rev:{path}",
                          str(ROOT / path)], capture_output=True, text=True, timeout=60)
    assert res.returncode != 0 and "no-such-rev" in res.stderr


def test_the_ablations_side_by_side_table_is_read_back_as_the_claims_that_made_it(tmp_path):
    from guardrl.analysis.claims import by_variant

    def table(verdict, value, low, high):
        return pd.DataFrame({"id": ["F2a", "F3a"], "claimed": ["> 5", "< 2"], "verdict": [verdict, "not computed"],
                             "value": [value, float("nan")], "ci_low": [low, float("nan")],
                             "ci_high": [high, float("nan")]})

    md = tmp_path / "claims_by_variant.md"
    md.write_text(by_variant({"base": table("inconclusive", 3.93, 0.0193, 6.83),
                              "eps_0.2": table("reproduced", 4.13, float("-inf"), 23.0)}))
    back = moved_verdicts.read_table(str(md)).set_index(["variant", "id"])
    assert back.loc[("base", "F2a"), "verdict"] == "inconclusive" and back.loc[("base", "F2a"), "ci_low"] == 0.0193
    assert back.loc[("eps_0.2", "F2a"), "ci_low"] == float("-inf") and back.loc[("eps_0.2", "F2a"), "ci_high"] == 23
    assert back.loc[("base", "F3a"), "verdict"] == "not computed" and pd.isna(back.loc[("base", "F3a"), "value"])
    table_, compared = moved_verdicts.moved(back.reset_index(), back.reset_index().assign(verdict="reproduced"))
    assert compared == 4 and len(table_) == 3  # base's F2a and both F3a rows moved (F3a: not computed -> reproduced)
