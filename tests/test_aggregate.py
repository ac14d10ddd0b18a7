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


def test_one_seed_keeps_every_column_with_no_interval():
    """A one-seed scale (issue 45, case 11): every interval column is there, NaN, and the table says n/a."""
    final = final_summary(method_summary(run_means(episodes(n_seeds=1))))
    for metric in METRICS:
        assert final[f"{metric}_ci_low"].isna().all() and final[f"{metric}_ci_high"].isna().all()
    text = markdown(final)
    assert "[n/a]" in text and "nan" not in text


def test_value_means_average_over_seeds():
    grid = pd.DataFrame({"method": "cbf_decay", "step": 5, "facing": "obstacle", "x": [0.0, 0.0, 1.0, 1.0], "y": [0.0] * 4,
                         "in_obstacle": False, "in_collision": False, "seed": [0, 1, 0, 1], "value": [1.0, 3.0, -2.0, 0.0]})
    out = value_means(grid)
    assert out.set_index("x")["value"].to_dict() == {0.0: 2.0, 1.0: -1.0}
    assert (out["n_seeds"] == 2).all()


def _eval_table(path, changes=()):
    from guardrl.evaluate import COLUMNS

    row = {c: 0.0 for c in COLUMNS} | {"method": "sac", "mode": "with_cbf", "goal_reached": True, "return": 10.0}
    table = pd.DataFrame([row, {**row, "episode": 1.0}])
    for (index, column), value in dict(changes).items():
        table.loc[index, column] = value
    table.to_csv(path, index=False)
    return path


def test_read_episodes_refuses_a_missing_value_naming_file_row_and_column(tmp_path):
    """A NaN return would vanish from every mean without a word (issue 20): refused instead."""
    from guardrl.evaluate import read_episodes

    good = _eval_table(tmp_path / "good.csv")
    assert len(read_episodes([good, good])) == 4
    bad = _eval_table(tmp_path / "bad.csv", {(1, "return"): float("nan")})
    with pytest.raises(ValueError, match=r"bad\.csv: 1 row\(s\).*data row 2, column 'return'"):
        read_episodes([good, bad])
    inf = _eval_table(tmp_path / "inf.csv", {(0, "zone_share"): float("inf")})
    with pytest.raises(ValueError, match="column 'zone_share'"):
        read_episodes([inf])
    pd.read_csv(good).drop(columns="zone_share").to_csv(tmp_path / "short.csv", index=False)
    with pytest.raises(ValueError, match=r"short\.csv: not an evaluation table.*zone_share"):
        read_episodes([tmp_path / "short.csv"])


def test_read_episodes_refuses_missing_or_repeated_rows_of_the_shared_grid(tmp_path):
    """Issue 33: a step dropped from one seed's table, or one episode row, moved the final returns
    (and emptied an interval) without a word; each table must hold the grid its runs share."""
    from guardrl.evaluate import read_episodes

    def table(path, steps=(100, 200), episodes=3, drop=None, seed=0):
        rows = pd.read_csv(_eval_table(tmp_path / "one.csv")).iloc[:1]
        grid = pd.concat([rows.assign(step=st, mode=mo, episode=ep, seed=seed) for st in steps
                          for mo in ("with_cbf", "without_cbf") for ep in range(episodes)], ignore_index=True)
        if drop is not None:
            grid = grid.drop(index=drop)
        grid.to_csv(path, index=False)
        return path

    a, b = table(tmp_path / "a.csv"), table(tmp_path / "b.csv", seed=1)
    assert len(read_episodes([a, b])) == 24
    no_step = table(tmp_path / "no_step.csv", steps=(100,), seed=1)
    with pytest.raises(ValueError, match=r"no_step\.csv: 6 row\(s\) missing.*first step 200"):
        read_episodes([a, no_step])
    one_row = table(tmp_path / "one_row.csv", drop=4, seed=1)
    with pytest.raises(ValueError, match=r"one_row\.csv: 1 row\(s\) missing.*step 100, mode without_cbf, episode 1"):
        read_episodes([a, one_row])
    twice = pd.read_csv(a)
    pd.concat([twice, twice.iloc[[3]]]).to_csv(tmp_path / "twice.csv", index=False)
    with pytest.raises(ValueError, match=r"twice\.csv: 1 repeated row"):
        read_episodes([tmp_path / "twice.csv"])
