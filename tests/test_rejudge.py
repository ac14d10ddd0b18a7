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
    assert list(table.index) == [c.id for c in CLAIMS]
    assert set(table["rules"]) == {f"{RULES}, re-judged after the fact (first published under round two)"}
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


def _rejudge(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "scripts" / "rejudge.py"), *args], capture_output=True, text=True,
                          timeout=300)


def test_the_budget_sweeps_base_point_is_the_laptop_runs_judged_on_the_sweeps_two_methods(tmp_path):
    sweep = tmp_path / "budget_sweep.csv"
    published = pd.read_csv(ROOT / "docs" / "figures" / "budget_sweep.csv")
    published.to_csv(sweep, index=False)
    res = _rejudge(str(ROOT / "bench" / "calibration_shapes" / "laptop_38d781b.npz"), "--total-steps", "120000",
                   "--out", str(tmp_path / "base"), "--was", "round two", "--methods", "cbf_decay", "cbf_filter",
                   "--sweep", str(sweep), "--variant", "results/budget/base", "--replace")
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(sweep)
    base = table[table["variant"] == "base"].set_index("id")
    assert set(base["rules"]) == {f"{RULES}, re-judged after the fact (first published under round two)"}
    for cid in ("F1a", "F1b", "F2b", "F3a", "F3b"):  # the rules SAC's or CBF Reward's runs make
        assert base.loc[cid, "verdict"] == "not computed" and "not trained at this scale" in base.loc[cid, "note"]
    # F8 on the two methods' starts alone: the laptop run's 40 starts of four policies are 20 of two
    assert base.loc["F8", "n"] == "20 starts, 2 policies" and base.loc["F8", "value"] == 0.75
    # the other points' rows are as they were; the figure is drawn beside the table
    others = table[table["variant"] != "base"].reset_index(drop=True)
    pd.testing.assert_frame_equal(others, published[published["variant"] != "base"].reset_index(drop=True))
    assert sweep.with_suffix(".png").exists() and not sweep.with_suffix(".pdf").exists()


def test_another_runs_samples_are_refused_before_anything_is_written(tmp_path):
    sweep = tmp_path / "budget_sweep.csv"
    sweep.write_bytes((ROOT / "docs" / "figures" / "budget_sweep.csv").read_bytes())
    res = _rejudge(str(ROOT / "bench" / "calibration_shapes" / "workstation_611b8c5.npz"), "--total-steps", "120000",
                   "--out", str(tmp_path / "base"), "--was", "round two", "--methods", "cbf_decay", "cbf_filter",
                   "--sweep", str(sweep), "--variant", "results/budget/base", "--replace")
    assert res.returncode != 0 and "not that variant's runs" in res.stderr
    assert sweep.read_bytes() == (ROOT / "docs" / "figures" / "budget_sweep.csv").read_bytes()
    assert not (tmp_path / "base").exists()


def test_an_unknown_method_is_refused_by_name(tmp_path):
    res = _rejudge(str(ROOT / "bench" / "calibration_shapes" / "laptop_38d781b.npz"), "--total-steps", "120000",
                   "--out", str(tmp_path), "--was", "round two", "--methods", "cbf_decay", "cbf_fliter")
    assert res.returncode != 0 and "'cbf_fliter'" in res.stderr


def test_only_the_stored_rules_rows_are_replaced_and_they_carry_no_holm_entry(tmp_path):
    """The 1e6 run stored F2a's sample alone: its other rows keep round two's verdicts and label."""
    sweep = tmp_path / "budget_sweep.csv"
    published = pd.read_csv(ROOT / "docs" / "figures" / "budget_sweep.csv")
    was = published[published["variant"] == "t1m"].set_index("id")
    published.to_csv(sweep, index=False)
    args = [str(ROOT / "bench" / "calibration_shapes" / "budget_t1m_f2a.npz"), "--total-steps", "1000000",
            "--out", str(tmp_path / "t1m"), "--was", "round two", "--sweep", str(sweep), "--variant", "results/budget/t1m",
            "--replace"]
    res = _rejudge(*args, "--only", "F2a")
    assert res.returncode == 0, res.stderr
    table = pd.read_csv(sweep)
    assert list(table.columns) == list(published.columns) and len(table) == len(published)
    t1m = table[table["variant"] == "t1m"].set_index("id")
    assert t1m.loc["F2a", "verdict"] == "reproduced" and pd.isna(t1m.loc["F2a", "holm"])
    assert "re-judged alone" in t1m.loc["F2a", "note"] and "re-judged after the fact" in t1m.loc["F2a", "rules"]
    rest = t1m.drop(index="F2a")
    assert (rest["verdict"] == was.drop(index="F2a")["verdict"]).all()
    assert (rest["rules"] == was.drop(index="F2a")["rules"]).all()
    # a rule the stored samples do not hold is refused, and nothing is written
    before = sweep.read_bytes()
    res = _rejudge(*args, "--only", "F4a")
    assert res.returncode != 0 and "do not hold F4a" in res.stderr and sweep.read_bytes() == before
