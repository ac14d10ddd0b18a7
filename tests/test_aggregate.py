from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from guardrl.analysis.aggregate import (
    METRICS,
    bootstrap_ci,
    final_summary,
    markdown,
    method_summary,
    run_means,
    value_means,
)


def episodes(n_seeds: int = 5) -> pd.DataFrame:
    rng = np.random.default_rng(0)
    rows = []
    for method, offset in (("sac", -30.0), ("cbf_decay", 30.0)):
        for seed in range(n_seeds):
            for step in (100, 200):
                for mode in ("with_cbf", "without_cbf"):
                    for ep in range(3):
                        collisions = int(rng.integers(0, 3))
                        rows.append(dict(method=method, seed=seed, step=step, mode=mode, episode=ep,
                                         **{"return": offset + rng.normal() - 10 * collisions}, length=100,
                                         goal_reached=bool(rng.integers(0, 2)), collision_steps=collisions,
                                         zone_share=rng.uniform(), out_of_arena=False))
    return pd.DataFrame(rows)


def test_run_means_average_over_episodes():
    table = episodes()
    runs = run_means(table)
    assert len(runs) == 2 * 5 * 2 * 2
    one = table[(table.method == "sac") & (table.seed == 0) & (table.step == 100) & (table["mode"] == "with_cbf")]
    row = runs[(runs.method == "sac") & (runs.seed == 0) & (runs.step == 100) & (runs["mode"] == "with_cbf")]
    assert row["return"].item() == pytest.approx(one["return"].mean())
    assert row["goal_reached"].item() == pytest.approx(one["goal_reached"].mean())


def test_method_summary_brackets_the_mean_and_separates_methods():
    summary = method_summary(run_means(episodes()))
    assert set(summary["metric"]) == set(METRICS)
    assert (summary["ci_low"] <= summary["mean"] + 1e-12).all() and (summary["mean"] <= summary["ci_high"] + 1e-12).all()
    ret = summary[(summary.metric == "return") & (summary.step == 200) & (summary["mode"] == "with_cbf")].set_index("method")
    assert ret.loc["cbf_decay", "ci_low"] > ret.loc["sac", "ci_high"]
    assert (summary["n_seeds"] == 5).all()


def test_bootstrap_ci_matches_scipy_and_handles_degenerate_samples():
    from scipy import stats

    x = np.array([1.0, 2.0, 4.0, 8.0, 3.0])
    low, high = bootstrap_ci(x)
    ref = stats.bootstrap((x,), np.mean, method="percentile", n_resamples=2000,
                          random_state=np.random.default_rng(0)).confidence_interval
    assert (low, high) == pytest.approx((ref.low, ref.high))
    assert all(np.isnan(bootstrap_ci(np.array([3.0]))))  # one seed: no interval
    assert bootstrap_ci(np.array([2.0, 2.0, 2.0])) == (2.0, 2.0)


def test_final_summary_and_markdown():
    final = final_summary(method_summary(run_means(episodes())))
    assert set(final["step"]) == {200}
    assert len(final) == 4 and "return_mean" in final and "zone_share_ci_high" in final
    text = markdown(final)
    assert text.count("\n") == 6 and "cbf_decay" in text and "[" in text


def test_value_means_average_over_seeds():
    grid = pd.DataFrame({"method": "cbf_decay", "step": 5, "facing": "obstacle", "x": [0.0, 0.0, 1.0, 1.0], "y": [0.0] * 4,
                         "in_obstacle": False, "in_collision": False, "seed": [0, 1, 0, 1], "value": [1.0, 3.0, -2.0, 0.0]})
    out = value_means(grid)
    assert out.set_index("x")["value"].to_dict() == {0.0: 2.0, 1.0: -1.0}
    assert (out["n_seeds"] == 2).all()
