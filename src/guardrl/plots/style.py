"""Shared look of the figures: method colours and names, and saving PDF + PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

#: The paper's colours: filter green, reward orange, decay blue (Fig. front_page); SAC grey.
COLOURS = {"sac": "0.35", "cbf_filter": "tab:green", "cbf_reward": "tab:orange", "cbf_decay": "tab:blue"}
LABELS = {"sac": "SAC", "cbf_filter": "CBF Filter", "cbf_reward": "CBF Reward", "cbf_decay": "CBF Decay"}
OUTCOME_COLOURS = {"hit": "tab:red", "goal": "tab:green", "out": "tab:orange"}

plt.rcParams.update({"figure.dpi": 100, "font.size": 9, "axes.titlesize": 9, "legend.fontsize": 8})


def save(fig: plt.Figure, out: str | Path, scale: str | None = None) -> None:
    """Write ``out`` (PDF) and a PNG beside it; the scale goes in the lower right corner."""
    if scale:
        fig.text(0.995, 0.005, f"scale: {scale}", ha="right", va="bottom", fontsize=7, color="0.45")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    # No creation date: the same table gives the same bytes (CI compares local and SLURM runs).
    fig.savefig(out, bbox_inches="tight", metadata={"CreationDate": None})
    fig.savefig(out.with_suffix(".png"), dpi=130, bbox_inches="tight")
    plt.close(fig)
