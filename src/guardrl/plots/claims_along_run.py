"""Fig. claims_along_run: each finding's verdict at each evaluation step of one run (finding x step grid).

Only the rules whose meaning does not depend on the run's length T (``claims.ALONG_RUN``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch

from guardrl.plots.style import plt, save

VERDICTS = ("reproduced", "inconclusive", "not reproduced", "not computed")
VERDICT_COLOURS = ("tab:green", "gold", "tab:red", "0.85")


def plot(table: pd.DataFrame, out: str | Path, scale: str | None = None) -> None:
    """``table``: the along-run study (step, total_steps, id, verdict, ...), one cell per (finding, step)."""
    ids = list(dict.fromkeys(table["id"]))
    budgets = sorted(table["step"].unique())
    code = {v: i for i, v in enumerate(VERDICTS)}
    grid = (table.assign(code=table["verdict"].map(code)).pivot(index="id", columns="step", values="code")
            .reindex(index=ids, columns=budgets))
    fig, ax = plt.subplots(figsize=(1.2 + 0.55 * len(budgets), 0.6 + 0.28 * len(ids)))
    ax.imshow(grid.to_numpy(dtype=float), cmap=ListedColormap(VERDICT_COLOURS), vmin=-0.5, vmax=len(VERDICTS) - 0.5,
              aspect="auto")
    ax.set_yticks(np.arange(len(ids)), ids)
    ax.set_xticks(np.arange(len(budgets)), [f"{b / 1000:g}k" for b in budgets], rotation=90)
    ax.set_xlabel(f"evaluation step of one run of T = {int(table['total_steps'].max()):,} steps: "
                  "verdicts as if its evaluations had stopped there", fontsize=7)
    ax.set_xticks(np.arange(len(budgets) + 1) - 0.5, minor=True)
    ax.set_yticks(np.arange(len(ids) + 1) - 0.5, minor=True)
    ax.grid(which="minor", color="white", lw=1)
    ax.tick_params(which="minor", length=0)
    ax.legend(handles=[Patch(color=c, label=v) for v, c in zip(VERDICTS, VERDICT_COLOURS)], loc="upper left",
              bbox_to_anchor=(1.01, 1.0), frameon=False)
    save(fig, out, scale)


def draw(tables: list[str], out: str, cfg=None, scale: str | None = None) -> None:
    """The figure rule (:mod:`guardrl.figures`): the along-run verdict table in, the figure out."""
    plot(pd.read_csv(tables[0]), out, scale=scale)
