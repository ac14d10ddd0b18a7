"""Glue for the workflow: where its outputs live, logging to a rule's log file, config from params.

The output layout is defined here once; ``workflow/rules/common.smk`` builds every rule's
paths from these functions and CI's checks read the same lists.
"""

from __future__ import annotations

import logging
import re
import sys
from pathlib import Path
from typing import Any

from guardrl.config import DEFAULT_SCALE, Config, from_dict

__all__ = ["PAPER_FIGURES", "VARIANT_TABLES", "config_from_params", "figure_dir", "results_dir", "run_folders",
           "setup_logging", "stale_runs", "supersede", "variant_dir"]

#: The paper's figures (one rule each, drawn from the base variant of a scale).
PAPER_FIGURES = ("rew_ep_length", "value_func", "value_func_all", "traj", "traj_cbf", "unicycle", "front_page",
                 "claims_along_run")

#: The tables every variant of a scale gets, under ``<variant dir>/tables/``.
VARIANT_TABLES = ("eval_runs.csv", "eval_summary.csv", "final_summary.csv", "final_summary.md", "sim2real_gap.csv",
                  "sim2real_gap.md", "claims.csv", "claims.md", "claims_along_run.csv")


def results_dir(scale: str) -> str:
    """A scale's results: ``results/<scale>`` (its variants' folders, and scale-level tables and logs)."""
    return f"results/{scale}"


def variant_dir(scale: str, variant: str) -> str:
    """One variant's runs, evaluations, value maps, trajectories and tables: ``results/<scale>/<variant>``."""
    return f"{results_dir(scale)}/{variant}"


def recordings_dir(scale: str) -> str:
    """Where a scale's robot recordings go (inputs, not outputs): ``recordings/<scale>``."""
    return f"recordings/{scale}"


def figure_dir(scale: str) -> str:
    """Where a scale's figures go: ``figures/`` for the default scale, ``figures/<scale>/`` for another."""
    return "figures" if scale == DEFAULT_SCALE else f"figures/{scale}"


_RUN = re.compile(r"^results/(?P<scale>[^/]+)/(?P<variant>[^/]+)/runs/(?P<method>[^/]+)/seed(?P<seed>\d+)$")


def run_folders(root: Path) -> list[Path]:
    """Run folders at or under ``root`` (a run.yaml or training output), outside superseded/."""
    from guardrl.checkpoints import TRAINING_OUTPUT

    def is_run(p: Path) -> bool:
        return (p / "run.yaml").exists() or any((p / n).exists() for n in TRAINING_OUTPUT)

    if is_run(root):
        return [root]
    found = []
    for p in sorted(root.rglob("*")):
        if p.is_dir() and "superseded" not in p.relative_to(root).parts and is_run(p) \
                and not any(parent in found for parent in p.parents):
            found.append(p)
    return found


def stale_runs(root: str | Path, cfg: Config) -> list[Path]:
    """The run folders under ``root`` (laid out as ``results/<scale>/<variant>/runs/<method>/seed<N>``)
    that the scale's config ``cfg`` would not accept: another recorded config, or none readable."""
    import yaml

    from guardrl.config import upgrade_run_config

    stale = []
    for run in run_folders(Path(root)):
        m = _RUN.match(run.as_posix())
        if not m or m["scale"] != cfg.scale or m["variant"] not in cfg.variant_names():
            continue
        try:
            recorded = yaml.safe_load((run / "run.yaml").read_text())
        except (OSError, yaml.YAMLError):
            recorded = None
        if not isinstance(recorded, dict) or upgrade_run_config(recorded) != cfg.variant(m["variant"]).run_config(
                m["method"], int(m["seed"])):
            stale.append(run)
    return stale


def supersede(runs: list[Path]) -> list[tuple[Path, Path]]:
    """Move each run folder aside (never delete): ``results/<scale>/X`` to
    ``results/<scale>/superseded/X`` (``X.1``, ``X.2``, ... if taken). Returns (from, to) pairs.

    A folder a process is writing (its run lock held) is never moved: every folder's lock is
    taken first, and if one is held nothing moves (:class:`~guardrl.checkpoints.RunFolderBusy`
    names the holder).
    """
    import contextlib

    from guardrl.checkpoints import run_lock

    runs = [Path(r) for r in runs]
    moved = []
    with contextlib.ExitStack() as locks:
        for run in runs:
            locks.enter_context(run_lock(run, ["guardrl", "supersede"]))
        for run in runs:
            parts = run.parts
            if len(parts) > 2 and parts[0] == "results":
                target = Path(*parts[:2], "superseded", *parts[2:])
            else:
                target = run.parent / "superseded" / run.name
            k, final = 0, target
            while final.exists():
                k += 1
                final = target.with_name(f"{target.name}.{k}")
            final.parent.mkdir(parents=True, exist_ok=True)
            run.rename(final)
            moved.append((run, final))
    return moved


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
