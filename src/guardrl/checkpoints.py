"""Run folders: provenance, refusal on a config mismatch, atomic snapshots and resume checkpoints.

A run folder (``results/<scale>/runs/<method>/seed<seed>/``) holds::

    run.yaml             what determines the run (method, seed, env, cbf, sac, train)
    provenance.json      package versions, Python, platform, git commit, the command
    snapshots/step_<N>.zip   SB3 policy (actor + critics) after N training steps
    checkpoint/          the latest full resume checkpoint (model, replay buffer, states)
"""

from __future__ import annotations

import json
import logging
import os
import platform
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any

import yaml

__all__ = [
    "RunConfigMismatch",
    "latest_checkpoint",
    "open_run",
    "provenance",
    "replace_dir",
    "snapshot_path",
    "snapshot_steps_on_disk",
]

logger = logging.getLogger(__name__)

_PACKAGES = ("guardrl", "numpy", "torch", "gymnasium", "stable_baselines3", "cvxpy", "osqp", "pandas", "snakemake")


class RunConfigMismatch(RuntimeError):
    """A run folder holds a run made with another configuration."""


def provenance(command: list[str] | None = None) -> dict[str, Any]:
    """Package versions, interpreter, platform, git commit (and whether the tree had edits), the command."""
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    here = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                                cwd=here).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True,
                                    text=True, check=True, cwd=here).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        commit, dirty = None, None
    return {
        "command": list(command if command is not None else sys.argv),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git_commit": commit,
        "git_dirty": dirty,
        "packages": versions,
    }


def _diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for key in sorted(set(old) | set(new)):
            out += _diff(old.get(key, "<absent>"), new.get(key, "<absent>"), f"{prefix}{key}.")
        return out
    return [] if old == new else [f"{prefix[:-1]}: {old!r} in the folder, {new!r} asked"]


def open_run(out: Path, run_config: dict[str, Any], command: list[str] | None = None) -> Path:
    """Create ``out`` for a run, or check that it holds this very run; never overwrite another.

    Raises :class:`RunConfigMismatch` naming each differing key. The provenance of every
    start (a resume appends one) goes to ``provenance.json``.
    """
    out = Path(out)
    recorded = out / "run.yaml"
    if recorded.exists():
        old = yaml.safe_load(recorded.read_text())
        differences = _diff(old, run_config)
        if differences:
            raise RunConfigMismatch(
                f"{out} holds a run made with another config; refusing to overwrite it. Differences:\n  "
                + "\n  ".join(differences)
                + "\nUse another --out, or delete the folder to start over."
            )
    else:
        out.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(recorded, yaml.safe_dump(run_config, sort_keys=False))
    prov_file = out / "provenance.json"
    starts = json.loads(prov_file.read_text()) if prov_file.exists() else []
    starts.append(provenance(command))
    _atomic_write_text(prov_file, json.dumps(starts, indent=2))
    return out


def snapshot_path(run_dir: Path, step: int) -> Path:
    """Where the policy snapshot after ``step`` training steps lives."""
    return Path(run_dir) / "snapshots" / f"step_{step:09d}.zip"


def snapshot_steps_on_disk(run_dir: Path) -> list[int]:
    """The steps of the snapshots a run folder holds, sorted."""
    folder = Path(run_dir) / "snapshots"
    return sorted(int(p.stem.split("_")[1]) for p in folder.glob("step_*.zip")) if folder.exists() else []


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The resume checkpoint folder, if a complete one exists (see :func:`replace_dir`)."""
    run_dir = Path(run_dir)
    for name in ("checkpoint", "checkpoint.old"):
        folder = run_dir / name
        if (folder / "COMPLETE").exists():
            return folder
    return None


def replace_dir(staging: Path, final: Path) -> None:
    """Swap a fully written ``staging`` folder in for ``final``; a kill at any point leaves one
    complete folder (``final`` or ``final.old``) behind."""
    (staging / "COMPLETE").write_text("")
    old = final.with_name(final.name + ".old")
    if old.exists():
        shutil.rmtree(old)
    if final.exists():
        final.rename(old)
    staging.rename(final)
    if old.exists():
        shutil.rmtree(old)


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
