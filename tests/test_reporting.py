from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from guardrl.analysis import reporting
from guardrl.evaluate import COLUMNS


def episodes(returns: dict[str, np.ndarray], total_steps: int = 1000, steps=(600, 900, 1000),
             goal_above: float = 5.0) -> pd.DataFrame:
    """An evaluation table: ``returns[method]`` is seeds x scenarios, played at every step and mode
    (w/o CBF 1 lower); an episode reaches the goal when its return exceeds ``goal_above``."""
    rows = []
    for method, matrix in returns.items():
        for seed, row in enumerate(np.asarray(matrix, dtype=float)):
            for step in steps:
                for mode, shift in (("with_cbf", 0.0), ("without_cbf", -1.0)):
                    for k, r in enumerate(row):
                        rows.append({c: 0 for c in COLUMNS} | {"method": method, "seed": seed, "step": step,
                                    "mode": mode, "episode": k, "return": r + shift,
                                    "goal_reached": bool(r + shift > goal_above)})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def test_iqm_is_the_mean_of_the_middle_half():
    assert reporting.iqm(np.arange(8.0)) == pytest.approx(3.5)  # mean of 2, 3, 4, 5
    outlier = np.array([[1.0, 1.0], [1.0, 1.0], [1.0, -1e6], [1.0, 1.0]])
    assert reporting.iqm(outlier) == 1.0 and np.mean(outlier) < -1e5


def test_the_stratified_bootstrap_resamples_seeds_within_each_scenario():
    rng = np.random.default_rng(1)
    matrix = np.column_stack([rng.normal(0, 1, 8), rng.normal(100, 1, 8), rng.normal(-50, 5, 8)])
    low, high = reporting.stratified_bootstrap(matrix, lambda m: m.mean(axis=0), n_resamples=500)
    assert np.all(low >= matrix.min(axis=0)) and np.all(high <= matrix.max(axis=0))  # no value left its column
    assert np.all(low < matrix.mean(axis=0)) and np.all(matrix.mean(axis=0) < high)
    again = reporting.stratified_bootstrap(matrix, lambda m: m.mean(axis=0), n_resamples=500)
    assert np.array_equal(low, again[0]) and np.array_equal(high, again[1])  # seeded
    one = reporting.stratified_bootstrap(matrix[:1], reporting.iqm)
    assert np.isnan(one[0]) and np.isnan(one[1])  # one seed says nothing about the spread


def test_the_stratified_bootstrap_covers_the_iqm_at_its_level():
    rng = np.random.default_rng(2)
    population = rng.standard_t(3, 200_000)
    truth = reporting.iqm(population)
    hits = 0
    for _ in range(100):
        low, high = reporting.stratified_bootstrap(rng.choice(population, (20, 5)), reporting.iqm, 200,
                                                   seed=int(rng.integers(1 << 30)))
        hits += low <= truth <= high
    assert 0.85 <= hits / 100 <= 1.0


def test_a_performance_profile_counts_the_scores_above_each_threshold():
    matrix = np.array([[0.0, 1.0], [2.0, 3.0]])
    assert reporting.performance_profile(matrix, [-1, 0, 0.5, 2.5, 3]).tolist() == [1.0, 0.75, 0.75, 0.25, 0.0]


@pytest.mark.parametrize("rates,k", [([0.9, 0.6, 0.5, 0.1], 2), ([1.0] * 5, 5), ([0.0] * 5, 0)])
def test_learners_are_counted_with_the_exact_interval(rates, k):
    got, n, low, high = reporting.learners(np.array(rates))
    assert (got, n) == (k, len(rates))
    ci = stats.binomtest(k, n).proportion_ci(0.95, method="exact")
    assert (low, high) == pytest.approx((ci.low, ci.high))
    if k == n:
        assert high == 1.0 and low == pytest.approx(0.025 ** (1 / n))  # all learn: the one-sided worst case


def test_the_variance_split_recovers_known_components():
    rng = np.random.default_rng(3)
    groups = np.repeat(np.arange(300), 20)
    values = rng.normal(0, 2.0, 300)[groups] + rng.normal(0, 1.0, groups.size)
    between, within, share = reporting.variance_split(values, groups)
    assert between == pytest.approx(4.0, rel=0.2) and within == pytest.approx(1.0, rel=0.05)
    assert share == pytest.approx(0.8, abs=0.05)
    flat = reporting.variance_split(rng.normal(0, 1, 200), np.repeat(np.arange(10), 20))
    assert flat[0] < 0.1 and flat[2] < 0.1  # no seed effect: the between part is (near) 0, never negative
    with pytest.raises(ValueError, match="at least 2 groups"):
        reporting.variance_split(np.ones(5), np.zeros(5))


def test_the_summary_describes_each_method_and_mode_from_the_final_window_only():
    good = np.full((5, 3), 10.0)
    mixed = np.vstack([np.full((4, 3), 10.0), np.full((1, 3), -20.0)])
    table = episodes({"cbf_filter": good, "cbf_decay": mixed})
    early = table[table["step"] == 1000].assign(step=100, **{"return": -1e3})  # outside the window: ignored
    out = reporting.summary(pd.concat([table, early]), 1000, n_resamples=300).set_index(["method", "mode"])
    assert out.loc[("cbf_filter", "with_cbf"), "learners"] == 5
    decay = out.loc[("cbf_decay", "with_cbf")]
    assert decay["learners"] == 4 and decay["mean"] == pytest.approx(4.0) and decay["iqm"] == pytest.approx(10.0)
    assert decay["seed_share"] == pytest.approx(1.0)  # all its spread is between seeds
    assert out.loc[("cbf_decay", "without_cbf"), "mean"] == pytest.approx(3.0)
    assert (out["n_seeds"] == 5).all() and (out["n_scenarios"] == 3).all()
    md = reporting.markdown(out.reset_index())
    assert "4/5" in md and "IQM return" in md


def test_one_seed_is_described_with_no_interval_and_no_split():
    """A one-seed scale (issue 45, case 11): the summary stopped at the variance split."""
    out = reporting.summary(episodes({"cbf_filter": np.array([[10.0, 8.0, 9.0]])}), 1000, n_resamples=50)
    row = out.iloc[0]
    assert row["n_seeds"] == 1 and row["mean"] == pytest.approx(9.0) and row["learners"] == 1
    assert np.isnan(row["mean_low"]) and np.isnan(row["seed_share"])
    md = reporting.markdown(out)
    assert "9.00 [n/a]" in md and "nan" not in md


def test_profiles_fall_with_tau_and_lie_inside_their_bands():
    rng = np.random.default_rng(4)
    table = episodes({"sac": rng.normal(0, 5, (6, 4)), "cbf_filter": rng.normal(8, 1, (6, 4))})
    prof = reporting.profiles(table, 1000, n_taus=21, n_resamples=200)
    for _, part in prof.groupby(["method", "mode"]):
        share = part.sort_values("tau")["share"].to_numpy()
        assert np.all(np.diff(share) <= 0) and share[0] > 0.9 and share[-1] == 0.0
        assert np.all(part["low"] <= part["share"] + 1e-12) and np.all(part["share"] <= part["high"] + 1e-12)
    assert prof.groupby("mode")["tau"].nunique().eq(21).all()  # one grid per mode, shared by the methods


def test_a_missing_final_window_is_an_error_naming_it():
    with pytest.raises(ValueError, match="no final-window evaluations of 'sac'"):
        reporting.score_matrix(episodes({"sac": np.zeros((2, 2))}, steps=(100,)), 1000, "sac", "with_cbf")
