"""Shared look of the figures: method colours and names (from the method registry), saving PDF + PNG."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from guardrl.methods import method_names, spec  # noqa: E402

OUTCOME_COLOURS = {"hit": "tab:red", "goal": "tab:green", "out": "tab:orange"}



def label(method: str) -> str:
    """A method's name in figures (:data:`guardrl.methods.REGISTRY`)."""
    return spec(method).label


def colour(method: str) -> str:
    """A method's colour in figures (:data:`guardrl.methods.REGISTRY`)."""
    return spec(method).colour


def in_order(methods) -> list[str]:
    """The given methods in registry order (the order of every legend and panel row)."""
    present = set(methods)
    return [m for m in method_names() if m in present]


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
