"""Aggregation of the evaluation and value tables over episodes and seeds.

Confidence intervals over seeds come from ``scipy.stats.bootstrap`` (percentile method, seeded),
never from a hand-written resampler.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["METRICS", "bootstrap_ci", "final_summary", "markdown", "method_summary", "run_means", "value_means"]

#: Per-episode metrics of the evaluation table, averaged per (method, seed, step, mode).
METRICS = ("return", "length", "goal_reached", "collision_steps", "zone_share", "out_of_arena")


def run_means(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (method, seed, step, mode): the mean of each metric over the evaluation episodes."""
    table = episodes.astype({"goal_reached": float, "out_of_arena": float})
    return table.groupby(["method", "seed", "step", "mode"], as_index=False)[list(METRICS)].mean()


def bootstrap_ci(values: np.ndarray, confidence: float = 0.95, n_resamples: int = 2000, seed: int = 0,
                 method: str = "percentile") -> tuple[float, float]:
    """Bootstrap CI of the mean (``method``: scipy's "percentile" or "BCa"); a constant sample gives a
    zero-width CI, a single value none (NaN, NaN): one seed says nothing about the spread."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float("nan"), float("nan")
    if np.all(values == values[0]):
        return float(values.mean()), float(values.mean())
    res = stats.bootstrap((values,), np.mean, confidence_level=confidence, n_resamples=n_resamples,
                          method=method, random_state=np.random.default_rng(seed))
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def method_summary(runs: pd.DataFrame, confidence: float = 0.95, n_resamples: int = 2000) -> pd.DataFrame:
    """Per (method, step, mode, metric): mean over seeds, bootstrap CI, number of seeds (long format)."""
    rows = []
    for (method, step, mode), part in runs.groupby(["method", "step", "mode"]):
        for metric in METRICS:
            values = part[metric].to_numpy()
            low, high = bootstrap_ci(values, confidence, n_resamples)
            rows.append({"method": method, "step": step, "mode": mode, "metric": metric,
                         "mean": float(values.mean()), "ci_low": low, "ci_high": high, "n_seeds": len(values)})
    return pd.DataFrame(rows)


def final_summary(summary: pd.DataFrame) -> pd.DataFrame:
    """The last step of each method, one row per (method, mode), a column per metric (mean [CI]).

    Every column is kept, an interval NaN where one seed gives none (``pivot_table`` would drop it)."""
    last = summary[summary["step"] == summary.groupby("method")["step"].transform("max")]
    stats_ = ["mean", "ci_low", "ci_high"]
    wide = last.pivot_table(index=["method", "mode", "step"], columns="metric", values=stats_)
    wide = wide.reindex(columns=pd.MultiIndex.from_product([stats_, sorted(last["metric"].unique())]))
    wide.columns = [f"{metric}_{stat}" for stat, metric in wide.columns]
    return wide.reset_index()


def markdown(final: pd.DataFrame) -> str:
    """The final summary as a Markdown table: mean [95% CI] of the main metrics ("n/a" for no interval)."""
    shown = ["return", "goal_reached", "collision_steps", "zone_share"]
    table = final[["method", "mode", "step"]].copy()
    for metric in shown:
        table[metric] = [
            f"{m:.2f} [n/a]" if np.isnan(lo) else f"{m:.2f} [{lo:.2f}, {hi:.2f}]"
            for m, lo, hi in zip(final[f"{metric}_mean"], final[f"{metric}_ci_low"], final[f"{metric}_ci_high"])
        ]
    return table.to_markdown(index=False) + "\n"


def value_means(values: pd.DataFrame) -> pd.DataFrame:
    """Per (method, step, facing, cell): the critic value averaged over seeds."""
    keys = ["method", "step", "facing", "x", "y", "in_obstacle", "in_collision"]
    out = values.groupby(keys, as_index=False).agg(value=("value", "mean"), value_std=("value", "std"),
                                                    n_seeds=("seed", "nunique"))
    return out
