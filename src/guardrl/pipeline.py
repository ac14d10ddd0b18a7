"""Glue for the workflow: where its outputs live, logging to a rule's log file, config from params.

The output layout is defined here once; ``workflow/rules/common.smk`` builds every rule's
paths from these functions and CI's checks read the same lists.
"""

from __future__ import annotations

import logging
import sys
from typing import Any

from guardrl.config import DEFAULT_SCALE, Config, from_dict

__all__ = ["PAPER_FIGURES", "VARIANT_TABLES", "config_from_params", "figure_dir", "results_dir", "setup_logging",
           "variant_dir"]

#: The paper's figures (one rule each, drawn from the base variant of a scale).
PAPER_FIGURES = ("rew_ep_length", "value_func", "value_func_all", "traj", "traj_cbf", "unicycle", "front_page",
                 "claims_budget")

#: The tables every variant of a scale gets, under ``<variant dir>/tables/``.
VARIANT_TABLES = ("eval_runs.csv", "eval_summary.csv", "final_summary.csv", "final_summary.md", "sim2real_gap.csv",
                  "sim2real_gap.md", "claims.csv", "claims.md", "claims_by_budget.csv")


def results_dir(scale: str) -> str:
    """A scale's results: ``results/<scale>`` (its variants' folders, and scale-level tables and logs)."""
    return f"results/{scale}"


def variant_dir(scale: str, variant: str) -> str:
    """One variant's runs, evaluations, value maps, trajectories and tables: ``results/<scale>/<variant>``."""
    return f"{results_dir(scale)}/{variant}"


def figure_dir(scale: str) -> str:
    """Where a scale's figures go: ``figures/`` for the default scale, ``figures/<scale>/`` for another."""
    return "figures" if scale == DEFAULT_SCALE else f"figures/{scale}"


def setup_logging(log_file: str | None, threads: int = 1) -> None:
    """Send guardrl's (and warnings') logging to the rule's log file; cap torch's threads.

    Each job gets one core (``threads: 1`` in the rules), so torch must not use more.
    """
    import torch

    torch.set_num_threads(threads)
    handler: logging.Handler = logging.FileHandler(log_file, mode="w") if log_file else logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(logging.INFO)
    logging.captureWarnings(True)


def config_from_params(sections: dict[str, Any]) -> Config:
    """The sections a rule gets as params (the whole config was checked when the DAG was parsed)."""
    return from_dict(sections, source="workflow params", check=False)
