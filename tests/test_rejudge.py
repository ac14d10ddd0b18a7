"""scripts/rejudge.py: a published run re-judged from its stored samples, by this checkout's rules."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

from guardrl.analysis.claims import CLAIMS, RULES, judge, load_samples

ROOT = Path(__file__).resolve().parents[1]


def test_a_stored_run_is_re_judged_and_says_so(tmp_path):
    shapes = ROOT / "bench" / "calibration_shapes" / "workstation_611b8c5.npz"
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "rejudge.py"), str(shapes), "--total-steps", "280000",
                          "--out", str(tmp_path), "--was", "round two"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "claims.md").read_text()
    assert "re-judged after the fact" in text and "round two" in text and RULES in text
    table = pd.read_csv(tmp_path / "claims.csv").set_index("id")
    assert list(table.index) == [c.id for c in CLAIMS] and set(table["rules"]) == {RULES}
    samples = load_samples(shapes)
    assert table.loc["F2a", "verdict"] == judge("F2a", samples["F2a"]).verdict == "reproduced"
    # the published copy is what the script makes from the stored samples
    published = pd.read_csv(ROOT / "docs" / "figures" / "workstation" / "claims.csv").set_index("id")
    assert (published["verdict"] == table["verdict"]).all()


def test_a_partial_sample_file_leaves_the_other_rules_not_computed(tmp_path):
    shapes = ROOT / "bench" / "calibration_shapes" / "budget_t1m_f2a.npz"
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "rejudge.py"), str(shapes), "--total-steps", "1000000",
                          "--out", str(tmp_path), "--was", "round two"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(tmp_path / "claims.csv").set_index("id")
    assert table.loc["F2a", "verdict"] == "reproduced" and table.loc["F2a", "interval"] == "betting"
    assert (table.drop(index="F2a")["verdict"] == "not computed").all()
