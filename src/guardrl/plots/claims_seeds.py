"""Fig. claims_seeds: every rule's per-seed values against its threshold, one panel per rule.

What each verdict's mean and interval summarise: the seeds themselves (a strip of points per
method, its mean as a bar), in the manner of rliable's per-run plots. Drawn from the claims rule's
``claims_seeds.csv`` (:func:`guardrl.analysis.claims.per_seed_table`); F6a's points are each Decay
seed's early map against Filter's seed-averaged map (its statistic averages the maps first, so the
points are a picture of the spread, not the statistic), F8's each start's agreement.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from guardrl.methods import method_names
from guardrl.plots.style import colour, plt, save


def _colour(label: str) -> str:
    first = label.split()[0]
    return colour(first) if first in method_names() else "0.35"


def plot(table: pd.DataFrame, verdicts: pd.DataFrame | None, out: str | Path, scale: str | None = None) -> None:
    """``table``: the per-seed values (id, sample, label, index, value, threshold); ``verdicts``: the
    claims table (its verdict and value in each panel's title), or None."""
    ids = list(dict.fromkeys(table["id"]))
    cols = 6
    rows = int(np.ceil(len(ids) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(1.9 * cols, 2.0 * rows), squeeze=False)
    said = verdicts.set_index("id") if verdicts is not None else None
    rng = np.random.default_rng(0)  # the points' horizontal jitter only
    for ax, cid in zip(axes.flat, ids):
        part = table[table["id"] == cid]
        for i, (sample, group) in enumerate(part.groupby("sample", sort=True)):
            label = group["label"].iloc[0]
            x = i + rng.uniform(-0.18, 0.18, size=len(group))
            ax.scatter(x, group["value"], s=10, color=_colour(label), alpha=0.8, lw=0)
            ax.hlines(group["value"].mean(), i - 0.3, i + 0.3, color="k", lw=1.5)
        threshold = float(part["threshold"].iloc[0])
        kind = part["kind"].iloc[0]
        if kind != "difference":  # a pairwise rule's threshold is on the difference, not on either method
            ax.axhline(threshold, color="tab:red", lw=0.8, ls="--")
        labels = [g["label"].iloc[0] for _, g in part.groupby("sample", sort=True)]
        ax.set_xticks(range(len(labels)), [lab.replace(" ", "\n", 1) if len(lab) > 12 else lab for lab in labels],
                      fontsize=6)
        ax.set_xlim(-0.6, len(labels) - 0.4)
        title = cid
        if said is not None and cid in said.index:
            title += f": {said.loc[cid, 'verdict']}"
        ax.set_title(title, fontsize=8)
        ax.tick_params(axis="y", labelsize=6)
    for ax in list(axes.flat)[len(ids):]:
        ax.axis("off")
    fig.suptitle("per-seed values of each rule (points), their mean (bar) and the threshold (dashed; "
                 "pairwise rules: the threshold is on the difference)", fontsize=8)
    fig.tight_layout()
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the per-seed table and the verdicts in, the figure out."""
    plot(pd.read_csv(tables[0]), pd.read_csv(tables[1]), out, scale=scale)
