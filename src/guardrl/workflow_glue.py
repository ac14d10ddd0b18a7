"""Glue for the workflow: finding and superseding run folders, logging to a rule's log file
(a job's config from its params: :func:`guardrl.stages.config_of`). Where outputs live is :mod:`guardrl.layout`'s."""

from __future__ import annotations

import logging
import sys
from pathlib import Path
from typing import Any

from guardrl.config import Config
from guardrl.layout import SUPERSEDED, parse_run_dir, superseded

__all__ = ["run_folders", "setup_logging", "stale_runs", "supersede"]

def run_folders(root: Path) -> list[Path]:
    """Run folders at or under ``root`` (a run.yaml or training output), outside superseded/."""
    from guardrl.run_folder import TRAINING_OUTPUT

    def is_run(p: Path) -> bool:
        return (p / "run.yaml").exists() or any((p / n).exists() for n in TRAINING_OUTPUT)

    if is_run(root):
        return [root]
    found = []
    for p in sorted(root.rglob("*")):
        if p.is_dir() and SUPERSEDED not in p.relative_to(root).parts and is_run(p) \
                and not any(parent in found for parent in p.parents):
            found.append(p)
    return found


def stale_runs(root: str | Path, cfg: Config) -> list[Path]:
    """The run folders under ``root`` (laid out as ``results/<scale>/<variant>/runs/<method>/seed<N>``)
    that the scale's config ``cfg`` would not accept: another recorded config, or none readable."""
    from guardrl.identity import recorded, run_identity

    stale = []
    for run in run_folders(Path(root)):
        m = parse_run_dir(run)
        if not m or m["scale"] != cfg.scale or m["variant"] not in cfg.variant_names():
            continue
        if recorded(run) != run_identity(cfg.variant(m["variant"]), m["method"], m["seed"]):
            stale.append(run)
    return stale


def supersede(runs: list[Path]) -> list[tuple[Path, Path]]:
    """Move each run folder aside (never delete): ``results/<scale>/X`` to
    ``results/<scale>/superseded/X`` (``X.1``, ``X.2``, ... if taken). Returns (from, to) pairs.

    A folder a process is writing (its run lock held) is never moved: every folder's lock is
    taken first, and if one is held nothing moves (:class:`~guardrl.run_folder.RunFolderBusy`
    names the holder).
    """
    import contextlib

    from guardrl.run_folder import run_lock

    runs = [Path(r) for r in runs]
    moved = []
    with contextlib.ExitStack() as locks:
        for run in runs:
            locks.enter_context(run_lock(run, ["guardrl", "supersede"]))
        for run in runs:
            target = superseded(run)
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
