"""Training runs: the run folders, snapshots, checkpoints and training log, for either backend.

:func:`train_seeds` trains one method on some seeds with the config's backend
(``train.backend``, see :mod:`guardrl.backends`) into one run folder per seed. It advances the
learner to each snapshot step, writes each seed's policy snapshot and training-log rows and,
every ``checkpoint_every`` steps, each seed's resume checkpoint. Started again after a kill,
it resumes every seed from its own checkpoint; seeds whose checkpoints lie at different steps
(a kill between two seeds' writes) are brought level first, the lagging ones alone, which
gives the same numbers because a seed's run does not depend on which seeds share its batch.
"""

from __future__ import annotations

import contextlib
import errno
import json
import logging
import shutil
import sys
from pathlib import Path

import pandas as pd

from guardrl.backends import backend, backend_spec
from guardrl.backends.common import TRAIN_LOG_COLUMNS, require_device
from guardrl.run_folder import (OUTPUTS_MANIFEST, DamagedRun, NoSpace, RunConfigMismatch, check_run, latest_checkpoint, load_policy, open_run,
                                 outputs_manifest, quarantine, remake_hint, replace_dir, run_lock, snapshot_path,
                                 verify_outputs)
from guardrl.config import Config, ConfigError, validate
from guardrl.identity import run_identity
from guardrl.layout import DONE
__all__ = ["train", "train_seeds"]

logger = logging.getLogger(__name__)


def train(cfg: Config, method: str, seed: int, out: str | Path, progress: bool | None = None,
          command: list[str] | None = None) -> Path:
    """Train one (method, seed) into ``out``; resume if it holds a checkpoint of this run.

    ``progress``: a progress bar (None: only on a terminal). Returns the run folder.
    Refuses (:class:`~guardrl.run_folder.RunConfigMismatch`) a folder made with another config.
    """
    return train_seeds(cfg, method, [seed], [out], progress, command)[0]


def _step(folder: Path | None) -> int:
    """The step of a checked checkpoint folder (0 for none)."""
    return 0 if folder is None else int(json.loads((folder / "step.json").read_text())["step"])


def train_seeds(cfg: Config, method: str, seeds: list[int], outs: list[str | Path], progress: bool | None = None,
                command: list[str] | None = None) -> list[Path]:
    """Train ``method`` on each of ``seeds`` into the matching folder of ``outs``; see the module doc."""
    if len(seeds) != len(outs) or len(set(seeds)) != len(seeds):
        raise ValueError(f"need one run folder per distinct seed, got seeds {seeds} and {len(outs)} folders")
    validate({"seeds": list(seeds)}, source="the seeds")  # the config's rule for seeds, before any folder exists
    if cfg.train.seed_axis == "vmap" and len(seeds) != cfg.train.seeds_per_job:
        raise ConfigError(f"train.seed_axis vmap: a job trains exactly train.seeds_per_job ({cfg.train.seeds_per_job}) "
                          f"seeds, got {len(seeds)}: a seed's bits depend on how many share its job, and its "
                          "run.yaml records seeds_per_job")
    require_device(cfg.train.backend, cfg.train.device)
    with contextlib.ExitStack() as locks:
        for out in outs:
            locks.enter_context(run_lock(Path(out), command))
        return _train_locked(cfg, method, seeds, outs, progress, command)


def _train_locked(cfg: Config, method: str, seeds: list[int], outs: list[str | Path], progress: bool | None,
                  command: list[str] | None) -> list[Path]:
    refused = []
    for seed, out in zip(seeds, outs):  # every folder checked before any is written
        try:
            check_run(Path(out), run_identity(cfg, method, seed))
        except RunConfigMismatch as err:
            refused.append((Path(out), err))
    if len(refused) > 1:  # one refusal for the job, one command for all of its folders
        first = refused[0][1]
        raise RunConfigMismatch(f"{len(refused)} of this job's run folders hold runs made with another config; the "
                                f"first: {first.problem}", [o for o, _ in refused], first.advice)
    if refused:
        raise refused[0][1]
    dirs = [open_run(Path(out), run_identity(cfg, method, seed), command) for seed, out in zip(seeds, outs)]
    snapshots = cfg.snapshot_steps()
    total = cfg.train.total_steps
    todo = []
    for seed, run_dir in zip(seeds, dirs):
        if all(snapshot_path(run_dir, s).exists() for s in snapshots):
            if (run_dir / OUTPUTS_MANIFEST).exists():
                verify_outputs(run_dir)  # a finished run's files are checked, not trusted
            else:  # stopped between its last snapshot and its manifest
                for s in snapshots:
                    load_policy(snapshot_path(run_dir, s))  # readable, or a clear error naming it
            logger.info("%s: complete (%d snapshots), nothing to do", run_dir, len(snapshots))
            _finish(run_dir, snapshots)
        else:
            todo.append((seed, run_dir))
    if not todo:
        return dirs
    if cfg.train.checkpoint_every >= total:
        logger.warning("train.checkpoint_every (%d) is train.total_steps: no checkpoint is written before the run "
                       "ends, so a run stopped early restarts from step 0 (set it below total_steps to resume)",
                       cfg.train.checkpoint_every)
    learner_cls = backend(cfg.train.backend)

    from tqdm.auto import tqdm

    disable = (not sys.stderr.isatty()) if progress is None else (not progress)
    # Each pass checks every checkpoint's manifest once (hashing its files) and hands the folder on.
    folders = {seed: latest_checkpoint(run_dir) for seed, run_dir in todo}
    with tqdm(total=total * len(todo), initial=sum(_step(f) for f in folders.values()),
              desc=f"{method} seeds {[s for s, _ in todo]}", unit="step", disable=disable, dynamic_ncols=True) as bar:
        while todo:
            folders = folders or {seed: latest_checkpoint(run_dir) for seed, run_dir in todo}
            at = {seed: _step(folders[seed]) for seed, _ in todo}
            start = min(at.values())
            group = [(s, d) for s, d in todo if at[s] == start][: backend_spec(cfg.train.backend).max_seeds]
            stop = min([step for step in at.values() if step > start] + [total])
            g_seeds, g_dirs = [s for s, _ in group], [d for _, d in group]
            g_folders = [folders[s] for s in g_seeds]
            folders = {}  # the next pass looks again: this one's checkpoints are superseded
            if start:
                learner = _load(learner_cls, cfg, method, g_seeds, g_folders)
                if learner is None:  # a damaged checkpoint was moved aside: look again
                    continue
                logger.info("%s seeds %s: resuming from step %d", method, g_seeds, start)
            else:
                learner = learner_cls.build(cfg, method, g_seeds)
                logger.info("%s seeds %s: starting, %d steps", method, g_seeds, total)
            for run_dir, folder in zip(g_dirs, g_folders):
                _truncate_log(run_dir, folder)
            for step in snapshots:
                if not start < step <= stop:
                    continue
                rows = learner.learn(step, bar)
                for k, run_dir in enumerate(g_dirs):
                    # the log's rows first, the snapshot second: a run whose every snapshot exists is
                    # complete, so its log must be too (a stop between the two resumes and rewrites both)
                    with _out_of_space("the training log and snapshot", run_dir, step):
                        _write_log(run_dir, rows[k])
                        path = snapshot_path(run_dir, step)
                        path.parent.mkdir(exist_ok=True)
                        tmp = path.with_name(path.stem + ".tmp" + path.suffix)
                        learner.save_snapshot(k, tmp)
                        tmp.replace(path)
                if step % cfg.train.checkpoint_every == 0 and step < total:
                    for k, run_dir in enumerate(g_dirs):
                        with _out_of_space("the resume checkpoint", run_dir, step):
                            _save_checkpoint(learner, k, run_dir, step)
                logger.info("%s seeds %s: step %d/%d", method, g_seeds, step, total)
            if stop == total:
                for run_dir in g_dirs:
                    _finish(run_dir, snapshots)
                todo = [(s, d) for s, d in todo if s not in g_seeds]
    return dirs


def _load(learner_cls, cfg: Config, method: str, seeds: list[int], folders: list[Path]):
    """The learner resumed from the seeds' checkpoint folders (their manifests checked), or None if
    one would not load (which is then found by loading each alone and moved aside, so the next try
    resumes from an earlier one)."""
    try:
        return learner_cls.load(cfg, method, seeds, folders)
    except Exception as err:  # noqa: BLE001 - any failure to read a checkpoint means it is damaged
        logger.warning("%s seeds %s: a checkpoint does not load (%s: %s)", method, seeds, type(err).__name__, err)
        failure = err
    moved = False
    for seed, folder in zip(seeds, folders):
        try:
            learner_cls.load(cfg, method, [seed], [folder])
        except Exception as err:  # noqa: BLE001
            quarantine(folder, f"{type(err).__name__}: {err}")
            moved = True
    if not moved:  # every checkpoint loads alone: not a damaged file, so not ours to hide
        raise failure
    return None


#: The errors of a write that found no room: a full disk, a quota, a file-size limit (``ulimit -f``).
_NO_SPACE = (errno.ENOSPC, errno.EDQUOT, errno.EFBIG)


@contextlib.contextmanager
def _out_of_space(what: str, run_dir: Path, step: int):
    """Turn a write's want of space into one :class:`~guardrl.run_folder.NoSpace` line (the
    half-written checkpoint removed, so that what it held is free again); other errors pass."""
    try:
        yield
    except OSError as err:
        if isinstance(err, NoSpace) or err.errno not in _NO_SPACE:
            raise
        shutil.rmtree(run_dir / "checkpoint.tmp", ignore_errors=True)
        kept = run_dir / "checkpoint" / "step.json"
        at = f"step {json.loads(kept.read_text())['step']}" if kept.exists() else "none yet: it restarts from step 0"
        raise NoSpace(err.errno, f"{err.strerror} writing {what} of {run_dir} at step {step}; nothing written "
                                 f"before is lost (resume checkpoint: {at}): free space and run the same command "
                                 "again to resume") from None


def _save_checkpoint(learner, k: int, run_dir: Path, step: int) -> None:
    staging = run_dir / "checkpoint.tmp"
    if staging.exists():
        shutil.rmtree(staging)
    staging.mkdir()
    learner.save_checkpoint(k, staging)
    log_rows = len(_read_log(run_dir / "train_log.csv"))  # checked on resume: a truncated log is refused
    (staging / "step.json").write_text(json.dumps({"step": step, "log_rows": log_rows}))
    replace_dir(staging, run_dir / "checkpoint")


def _read_log(path: Path) -> pd.DataFrame:
    """A run's ``train_log.csv`` (empty if none yet); refuses one whose header is not the log's."""
    if not path.exists() or not path.stat().st_size:
        return pd.DataFrame(columns=TRAIN_LOG_COLUMNS)
    try:
        table = pd.read_csv(path)
    except (ValueError, UnicodeDecodeError) as err:  # pandas' ParserError and EmptyDataError are ValueErrors
        raise DamagedRun(f"{path} is not a readable training log ({type(err).__name__}); {remake_hint(path.parent)}") from None
    if tuple(table.columns) != TRAIN_LOG_COLUMNS:
        raise DamagedRun(f"{path} is damaged: its header is not the training log's {list(TRAIN_LOG_COLUMNS)}; "
                         f"{remake_hint(path.parent)}")
    return table


def _write_log(run_dir: Path, rows: list[dict]) -> None:
    """Append ``rows`` to ``train_log.csv``, atomically."""
    old = _read_log(run_dir / "train_log.csv")
    _store_log(run_dir, pd.concat([old, pd.DataFrame(rows, columns=list(TRAIN_LOG_COLUMNS))], ignore_index=True)
               if rows else old)


def _truncate_log(run_dir: Path, checkpoint: Path | None) -> None:
    """Keep the log's rows up to the resume ``checkpoint``'s step (none without one); they must be
    as many as the checkpoint recorded, else the log was truncated or edited."""
    path = run_dir / "train_log.csv"
    step = _step(checkpoint)
    old = _read_log(path)
    old = old[old["step"] <= step]
    want = json.loads((checkpoint / "step.json").read_text()).get("log_rows") if checkpoint is not None else None
    if want is not None and len(old) != want:
        raise DamagedRun(f"{path} holds {len(old)} episode rows up to step {step}, but the checkpoint "
                         f"there recorded {want}: the log was truncated or edited; {remake_hint(run_dir)}")
    _store_log(run_dir, old)


def _store_log(run_dir: Path, table: pd.DataFrame) -> None:
    path = run_dir / "train_log.csv"
    tmp = path.with_name(path.name + ".tmp")
    table.to_csv(tmp, index=False)
    tmp.replace(path)


def _finish(run_dir: Path, snapshots: list[int]) -> None:
    """Drop the resume state (a finished run needs none) and write :data:`guardrl.layout.DONE`, the train
    rule's output: the one place it is written."""
    for name in ("checkpoint", "checkpoint.old"):
        if (run_dir / name).exists():
            shutil.rmtree(run_dir / name)
    manifest = run_dir / OUTPUTS_MANIFEST
    if not manifest.exists():  # written once; a rerun after Snakemake deleted done.json keeps it
        tmp = manifest.with_name(manifest.name + ".tmp")
        tmp.write_text(json.dumps(outputs_manifest(run_dir, snapshots), indent=2))
        tmp.replace(manifest)
    done = {"snapshots": [snapshot_path(run_dir, s).name for s in snapshots], "steps": snapshots[-1]}
    tmp = run_dir / f"{DONE}.tmp"
    tmp.write_text(json.dumps(done, indent=2))
    tmp.replace(run_dir / DONE)
