"""Ablations over the CBF's constants: what each variant of a scale changes, per method.

Pandas in, pandas out. For every variant that changes one config key (``cbf.eps``, say), and
the scale's ``base`` at that key's base value, :func:`ablation_table` gives per method the
final-window metrics below as the mean over seeds with a bootstrap 95% interval, computed
exactly as the claims' statistics are (:mod:`guardrl.analysis.claims`: the same final window,
per-seed means, BCa intervals with the same fallbacks).

Metrics (one value per seed, over the evaluations of the final window):

- ``return_with_cbf``, ``return_without_cbf``: the mean episode return in each mode;
- ``zone_share_with_cbf``, ``zone_share_without_cbf``: the share of steps taken in the zone;
- ``v_ratio``: w/ CBF, the applied ``v / v_des`` averaged over all zone steps (1: the QP never
  brakes);
- ``steer_share``: w/ CBF, the share of the constraint's correction carried by steering,
  ``sum |a_w d_omega| / (sum |a_w d_omega| + sum |a_v d_v|)`` over the zone steps (see
  :mod:`guardrl.evaluate`); undefined for a seed whose QP never corrected anything.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from guardrl.analysis.claims import in_final_window, one_sample

__all__ = ["COLUMNS", "METRICS", "ablation_table", "markdown", "seed_metrics"]

#: Metric name -> what it is (figure panel titles, table headers).
METRICS = {
    "return_with_cbf": "return w/ CBF",
    "return_without_cbf": "return w/o CBF",
    "zone_share_with_cbf": "share of steps in the zone, w/ CBF",
    "zone_share_without_cbf": "share of steps in the zone, w/o CBF",
    "v_ratio": "mean v / v_des in the zone (w/ CBF)",
    "steer_share": "share of the correction by steering (w/ CBF)",
}

#: Columns of the ablation table.
COLUMNS = ("key", "value", "variant", "method", "metric", "mean", "ci_low", "ci_high", "n_seeds")


def seed_metrics(episodes: pd.DataFrame, total_steps: int) -> pd.DataFrame:
    """Per (method, seed): every metric of :data:`METRICS` over the final window.

    ``episodes``: the evaluation table (:data:`guardrl.evaluate.COLUMNS`), one row per episode.
    """
    part = episodes[in_final_window(episodes["step"], total_steps)]
    if part.empty:
        raise ValueError(f"no evaluation in the final window (step > {0.8 * total_steps:g})")
    keys = ["method", "seed", "step", "mode"]
    per_eval = part.groupby(keys, as_index=False)[["return", "zone_share"]].mean()
    window = per_eval.groupby(["method", "seed", "mode"], as_index=False)[["return", "zone_share"]].mean()
    out = window.pivot_table(index=["method", "seed"], columns="mode", values=["return", "zone_share"])
    out.columns = [f"{metric}_{mode}" for metric, mode in out.columns]
    sums = part[part["mode"] == "with_cbf"].groupby(["method", "seed"])[
        ["zone_steps", "zone_v", "steer_fix", "brake_fix"]].sum()
    fix = sums["steer_fix"] + sums["brake_fix"]
    out["v_ratio"] = (sums["zone_v"] / sums["zone_steps"].where(sums["zone_steps"] > 0)).reindex(out.index)
    out["steer_share"] = (sums["steer_fix"] / fix.where(fix > 0)).reindex(out.index)
    return out.reset_index()[["method", "seed", *METRICS]]


def ablation_table(episodes: dict[str, pd.DataFrame], sweeps: dict[str, dict[str, float]],
                   total_steps: dict[str, int]) -> pd.DataFrame:
    """The tidy table of :data:`COLUMNS`.

    ``episodes``: each variant's evaluation table; ``sweeps``: per swept key, the variants on
    it and the key's value in each (``base`` included); ``total_steps``: each variant's T.
    """
    per_variant = {v: seed_metrics(t, total_steps[v]) for v, t in episodes.items()}
    rows = []
    for key, points in sweeps.items():
        for variant, value in sorted(points.items(), key=lambda kv: kv[1]):
            table = per_variant[variant]
            for method, part in table.groupby("method", sort=False):
                for metric in METRICS:
                    values = part[metric].dropna().to_numpy()
                    mean, low, high = one_sample(values) if len(values) else (np.nan, np.nan, np.nan)
                    rows.append({"key": key, "value": value, "variant": variant, "method": method,
                                 "metric": metric, "mean": mean, "ci_low": low, "ci_high": high,
                                 "n_seeds": len(values)})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def markdown(table: pd.DataFrame) -> str:
    """One Markdown table per swept key: a row per (value, method), a column per metric."""
    parts = []
    for key, part in table.groupby("key", sort=False):
        cells = part.assign(cell=[("n/a" if not np.isfinite(m) else f"{m:.3g} [{lo:.3g}, {hi:.3g}]")
                                  for m, lo, hi in zip(part["mean"], part["ci_low"], part["ci_high"])])
        wide = cells.pivot_table(index=["value", "variant", "method"], columns="metric", values="cell",
                                 aggfunc="first", sort=False)
        wide = wide[[m for m in METRICS if m in wide.columns]].rename(columns=METRICS).reset_index()
        parts.append(f"## {key}\n\n" + wide.to_markdown(index=False) + "\n")
    return "\n".join(parts)
