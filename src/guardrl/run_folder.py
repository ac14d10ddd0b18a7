"""Run folders: provenance, refusal on a config mismatch, atomic snapshots and resume checkpoints.

A run folder (``results/<scale>/<variant>/runs/<method>/seed<seed>/``) holds::

    run.yaml             what determines the run (method, seed, env, cbf, sac, train)
    provenance.json      package versions, Python, platform, git commit, the command
    snapshots/step_<N>.pt    the SAC policy (actor + critics) after N training steps: its
                             weights and the plain numbers that rebuild it, read with torch's
                             ``weights_only`` loading (no pickle: safe to read from anyone)
    checkpoint/          the latest full resume checkpoint, MANIFEST.json (sizes and SHA-256
                         of its files) written last; trusted input only (see docs/internals.md)
    train_log.csv        one row per training episode
    outputs.json         a finished run's snapshots, log and run.yaml: sizes and SHA-256
    done.json            written last: the run is complete (the train rule's output)
    .lock                held (``flock``) by the one process writing the folder
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import logging
import os
import pickle  # only for its UnpicklingError: nothing here unpickles
import platform
import shlex
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

import yaml

from guardrl.layout import DONE

__all__ = [
    "POLICY_FORMAT",
    "RunConfigMismatch",
    "RunFolderBusy",
    "NoSpace",
    "DONE_FILES",
    "OUTPUTS_MANIFEST",
    "DamagedRun",
    "NoSnapshot",
    "reading",
    "check_run",
    "load_snapshot",
    "outputs_manifest",
    "remake_hint",
    "verify_outputs",
    "quarantine",
    "run_lock",
    "load_policy",
    "save_policy",
    "latest_checkpoint",
    "open_run",
    "load_state",
    "git_state",
    "key_file",
    "provenance",
    "replace_dir",
    "save_state",
    "snapshot_path",
    "snapshot_steps_on_disk",
]

logger = logging.getLogger(__name__)

_PACKAGES = ("guardrl", "numpy", "torch", "gymnasium", "stable_baselines3", "cvxpy", "osqp", "pandas", "snakemake")


class RunConfigMismatch(RuntimeError):
    """A run folder holds a run made with another configuration (or one it cannot check).

    ``problem`` says what is wrong, ``advice`` what to do; the message ends with the command
    that moves ``folders`` aside (:func:`supersede_hint`).
    """

    def __init__(self, problem: str, folders: list[Path], advice: str = "Move it aside") -> None:
        self.problem, self.advice, self.folders = problem, advice, [Path(f) for f in folders]
        sep = "" if problem.endswith("\n") else " "
        super().__init__(f"{problem}{sep}{advice} with: {supersede_hint(self.folders)}")

    def __reduce__(self):  # picklable (multiprocessing, Snakemake) with its three arguments
        return type(self), (self.problem, self.folders, self.advice)


class RunFolderBusy(RuntimeError):
    """Another process is writing the run folder."""


class NoSpace(OSError):
    """A write of training output failed for want of space (``ENOSPC``, ``EDQUOT``, ``EFBIG``).

    Its message is one line naming what was being written, where, at which step, and the resume
    checkpoint that is intact; the command then exits 2 without a traceback."""


#: What a run folder holds once training has written to it (besides run.yaml).
TRAINING_OUTPUT = ("snapshots", "checkpoint", "checkpoint.old", "train_log.csv", "outputs.json", DONE)

#: A finished run's manifest: not a Snakemake output, so that Snakemake's deleting ``done.json``
#: before it reruns a train job (a changed config, later refused) loses none of it.
OUTPUTS_MANIFEST = "outputs.json"


def supersede_hint(outs: list[Path]) -> str:
    """The command that moves exactly these run folders aside (absolute paths: it works as
    printed from any directory, whatever config or overrides made the refusal)."""
    return "guardrl supersede --all " + " ".join(shlex.quote(str(Path(o).resolve())) for o in outs)


def _flock(fd: int, mode: int, busy: str) -> None:
    """Take ``flock`` ``mode`` on ``fd`` at once, or raise :class:`RunFolderBusy` with ``busy`` (its
    ``{holder}``: what the last writer recorded in the lock file)."""
    import fcntl

    try:
        fcntl.flock(fd, mode | fcntl.LOCK_NB)
    except BlockingIOError:
        holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or "unknown"
        raise RunFolderBusy(busy.replace("{holder}", holder)) from None  # a path may hold braces


@contextlib.contextmanager
def run_lock(out: Path, command: list[str] | None = None) -> Iterator[Path]:
    """Hold ``out/.lock`` (``flock``, released on any exit, SIGKILL included) while writing ``out``.

    Raises :class:`RunFolderBusy` at once, naming the holder, if another process holds it.
    """
    import fcntl

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    fd = os.open(out / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        _flock(fd, fcntl.LOCK_EX, f"{out} is being written or read by another process ({{holder}}, or a reader: "
                                  "evaluation, value maps, trajectories); refusing to write or move it now")
        os.ftruncate(fd, 0)
        os.pwrite(fd, json.dumps({"pid": os.getpid(), "host": platform.node(),
                                  "command": " ".join(command if command is not None else sys.argv)}).encode(), 0)
        yield out
    finally:
        os.close(fd)


@contextlib.contextmanager
def reading(run_dir: Path) -> Iterator[Path]:
    """Hold a shared lock on ``run_dir/.lock`` while reading a finished run (evaluation, value maps,
    trajectories): ``guardrl supersede`` (which takes the lock exclusively, :func:`run_lock`) then
    refuses to move the folder under a reader, naming it busy, and a reader never reads a folder a
    writer holds. A folder that cannot hold a lock file (read-only) is read without one. A folder
    that is gone but has a superseded copy is named as superseded."""
    import fcntl

    from guardrl.layout import superseded

    run_dir = Path(run_dir)
    if not run_dir.exists():
        moved = superseded(run_dir.resolve())
        if moved.exists() or moved.with_name(moved.name + ".1").exists():
            raise RunFolderBusy(f"{run_dir} was superseded (moved to {moved}) while this job waited to read it; "
                                "rerun the workflow, which trains it again")
        yield run_dir  # the reader's own check names what is missing
        return
    try:
        fd = os.open(run_dir / ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        yield run_dir
        return
    try:
        _flock(fd, fcntl.LOCK_SH, f"{run_dir} is being written or moved by another process ({{holder}}); read it "
                                  "once that is done")
        yield run_dir
    finally:
        os.close(fd)


def git_state(where: Path | None = None) -> tuple[str | None, bool | None]:
    """(commit, dirty) of the checkout holding ``where`` (guardrl's own by default): dirty where a
    tracked file has edits or an untracked one is there (an untracked scale file trains runs no
    commit holds); (None, None) outside git."""
    here = Path(where) if where is not None else Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], capture_output=True, text=True, check=True,
                                cwd=here).stdout.strip()
        dirty = bool(subprocess.run(["git", "status", "--porcelain", "--untracked-files=normal"],
                                    capture_output=True, text=True, check=True, cwd=here).stdout.strip())
    except (OSError, subprocess.CalledProcessError):
        return None, None
    return commit, dirty


def provenance(command: list[str] | None = None) -> dict[str, Any]:
    """Package versions, interpreter, platform, git commit (and whether the tree had edits), the command,
    and the kernels this process computes with (:func:`guardrl.kernels.state`: pinned or why not, the CPU)."""
    from guardrl import kernels

    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    commit, dirty = git_state()
    return {
        "command": list(command if command is not None else sys.argv),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git_commit": commit,
        "git_dirty": dirty,
        "packages": versions,
        "kernels": kernels.state(),
    }


def check_run(out: Path, run_config: dict[str, Any]) -> bool:
    """Whether ``out`` already holds this very run (False: it is new or empty); writes nothing.

    Raises :class:`RunConfigMismatch` naming each differing key if it holds another run, or
    training output without a readable ``run.yaml``.
    """
    from guardrl.identity import mismatch, recorded

    out = Path(out)
    old = recorded(out)
    if old is None or old == "unreadable":
        found = [name for name in TRAINING_OUTPUT if (out / name).exists()]
        if found or old == "unreadable":
            raise RunConfigMismatch(
                f"{out} holds training output ({', '.join(found) or 'run.yaml'}) but no readable run.yaml, so it "
                f"cannot be checked against this config; refusing to write into it.", [out])
        return False
    differences = mismatch(old, run_config)
    if differences:
        raise RunConfigMismatch(
            f"{out} holds a run made with another config; refusing to overwrite it. Differences:\n  "
            + "\n  ".join(differences) + "\n", [out],
            "Use another --out, or move the superseded runs aside (nothing is deleted)")
    return True


def open_run(out: Path, run_config: dict[str, Any], command: list[str] | None = None) -> Path:
    """Create ``out`` for a run, or check that it holds this very run; never overwrite another.

    Raises :class:`RunConfigMismatch` naming each differing key (:func:`check_run`). The
    provenance of every start (a resume appends one) goes to ``provenance.json``.
    """
    from guardrl.kernels import warn_if_unpinned

    out = Path(out)
    warn_if_unpinned(f"training into {out}")
    if not check_run(out, run_config):
        out.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(out / "run.yaml", yaml.safe_dump(run_config, sort_keys=False))
    prov_file = out / "provenance.json"
    starts = json.loads(prov_file.read_text()) if prov_file.exists() else []
    start = provenance(command)
    _check_same_kernels(out, starts, start["kernels"])
    starts.append(start)
    _atomic_write_text(prov_file, json.dumps(starts, indent=2))
    return out


def _check_same_kernels(out: Path, starts: list[dict[str, Any]], now: dict[str, Any]) -> None:
    """Refuse a resume whose kernels are not the run's: a pinned run resumed unpinned (or the other
    way round) would end with snapshots that match neither run (issue 45, case 5)."""
    before = [s.get("kernels", {}) for s in starts if isinstance(s, dict)]
    if not before or all(bool(k.get("pinned")) == bool(now["pinned"]) for k in before):
        return
    was = "pinned" if before[0].get("pinned") else f"not pinned ({before[0].get('reason', 'reason not recorded')})"
    raise RunConfigMismatch(
        f"{out} was trained with kernels {was}, and this process's are "
        f"{'pinned' if now['pinned'] else 'not pinned (' + now['reason'] + ')'}: resuming would mix two kernels' "
        "bits in one run.", [out],
        "Resume it with the kernels it started with (GUARDRL_KERNELS as then), or move it aside and retrain")


def snapshot_path(run_dir: Path, step: int) -> Path:
    """Where the policy snapshot after ``step`` training steps lives."""
    return Path(run_dir) / "snapshots" / f"step_{step:09d}.pt"


def snapshot_steps_on_disk(run_dir: Path) -> list[int]:
    """The steps of the snapshots a run folder holds, sorted."""
    folder = Path(run_dir) / "snapshots"
    return sorted(int(p.stem.split("_")[1]) for p in folder.glob("step_*.pt")) if folder.exists() else []


#: The ``format`` entry of a policy snapshot.
POLICY_FORMAT = "guardrl-sac-policy/1"


def save_policy(policy, path: str | Path) -> None:
    """Write an SB3 ``SACPolicy`` as a snapshot: tensors and plain numbers only (see :func:`load_policy`)."""
    import torch

    box = lambda space: {"low": space.low.tolist(), "high": space.high.tolist()}  # noqa: E731
    torch.save({"format": POLICY_FORMAT, "state_dict": policy.state_dict(), "net_arch": list(policy.net_arch),
                "observation_space": box(policy.observation_space), "action_space": box(policy.action_space)},
               str(path))


def load_policy(path: str | Path):
    """A policy snapshot as an SB3 ``SACPolicy``, ready to act (eval mode, CPU).

    Read with ``torch.load(weights_only=True)``: a snapshot cannot run code when loaded.
    """
    import numpy as np
    import torch
    from gymnasium import spaces
    from stable_baselines3.sac.policies import SACPolicy

    try:
        data = torch.load(str(path), map_location="cpu", weights_only=True)
    except (RuntimeError, EOFError, OSError, pickle.UnpicklingError) as err:
        raise ValueError(f"{path} is not a readable policy snapshot ({type(err).__name__}: {err})") from None
    if not isinstance(data, dict) or data.get("format") != POLICY_FORMAT:
        raise ValueError(f"{path} is not a policy snapshot of format {POLICY_FORMAT!r}")
    box = lambda d: spaces.Box(np.array(d["low"], np.float32), np.array(d["high"], np.float32))  # noqa: E731
    policy = SACPolicy(box(data["observation_space"]), box(data["action_space"]), lr_schedule=lambda _: 0.0,
                       net_arch=data["net_arch"])
    policy.load_state_dict(data["state_dict"])
    policy.set_training_mode(False)
    return policy


#: A finished run's manifest lists these files' sizes and SHA-256 besides its snapshots'.
DONE_FILES = ("train_log.csv", "run.yaml")


def outputs_manifest(run_dir: Path, steps: list[int]) -> dict[str, dict[str, Any]]:
    """Size and SHA-256 of a finished run's snapshots and :data:`DONE_FILES` (paths relative to the run)."""
    run_dir = Path(run_dir)
    files = [snapshot_path(run_dir, s) for s in steps] + [run_dir / n for n in DONE_FILES if (run_dir / n).exists()]
    return {f.relative_to(run_dir).as_posix(): {"size": f.stat().st_size, "sha256": _digest(f)} for f in files}


class DamagedRun(ValueError):
    """A finished run's file does not match what training wrote (its :data:`OUTPUTS_MANIFEST`)."""


def verify_outputs(run_dir: Path, only: list[str] | None = None) -> None:
    """Check a finished run's files (all, or the relative paths ``only``) against its manifest
    (:data:`OUTPUTS_MANIFEST`, written with ``done.json``).

    Raises :class:`DamagedRun` naming the file and the way out: training is deterministic, so the
    run re-made from nothing gives the same files. A run finished before manifests existed (none
    in its folder) is not checked.
    """
    run_dir = Path(run_dir)
    path = run_dir / OUTPUTS_MANIFEST
    if not path.exists():
        return
    try:
        manifest = json.loads(path.read_text())
        assert isinstance(manifest, dict)
    except (ValueError, UnicodeDecodeError, AssertionError):
        raise DamagedRun(f"{path} is unreadable; {remake_hint(run_dir)}") from None
    for name in (only if only is not None else manifest):
        file, want = run_dir / name, manifest.get(name)
        problem = (f"{file} is not in the run's manifest ({path.name})" if want is None else
                   f"{file} is missing" if not file.is_file() else
                   f"{file} has {file.stat().st_size} bytes, {path.name} says {want['size']}"
                   if file.stat().st_size != want["size"] else
                   f"{file} does not match its SHA-256 in {path.name} (damaged, or copied in from another run)"
                   if _digest(file) != want["sha256"] else None)
        if problem:
            raise DamagedRun(f"{problem}; {remake_hint(run_dir)}")


def remake_hint(run_dir: Path) -> str:
    """The way out of a damaged finished run: training is deterministic, so a re-made run is the same."""
    return (f"training is deterministic, so re-making the run gives the same files: move it aside with "
            f"`{supersede_hint([run_dir])}` and rerun")


class NoSnapshot(ValueError):
    """A step asked for that the run never snapshotted (its message names the steps it has)."""


def load_snapshot(run_dir: Path, step: int):
    """The policy snapshot of a finished run after ``step`` steps (:func:`load_policy`), checked first
    against the run's manifest (:func:`verify_outputs`)."""
    path = snapshot_path(run_dir, step)
    have = snapshot_steps_on_disk(run_dir)
    if step not in have and not path.exists():  # a step the run never snapshotted: not damage
        shown = ", ".join(map(str, have[:12])) + (f", ... {have[-1]}" if len(have) > 12 else "")
        raise NoSnapshot(f"{run_dir} has no snapshot at step {step}; its snapshots are at steps "
                         f"{shown or '(none)'}")
    verify_outputs(run_dir, [path.relative_to(Path(run_dir)).as_posix()])
    return load_policy(path)


def latest_checkpoint(run_dir: Path) -> Path | None:
    """The resume checkpoint folder, if an intact one exists (see :func:`replace_dir`).

    A checkpoint whose files do not match its manifest (truncated, overwritten, missing) is
    moved aside by :func:`quarantine`, with a warning naming the file; the previous one
    (``checkpoint.old``), if intact, is used instead.
    """
    run_dir = Path(run_dir)
    for name in ("checkpoint", "checkpoint.old"):
        folder = run_dir / name
        if not folder.exists():
            continue
        problem = _check_manifest(folder)
        if problem is None:
            return folder
        if problem != "incomplete":
            quarantine(folder, problem)
    return None


def quarantine(folder: Path, why: str) -> Path:
    """Move a damaged checkpoint aside to ``<run>/damaged/<name>-<k>`` (never deleted); warn."""
    folder = Path(folder)
    aside = folder.parent / "damaged"
    aside.mkdir(exist_ok=True)
    k = 0
    while (aside / f"{folder.name}-{k}").exists():
        k += 1
    target = aside / f"{folder.name}-{k}"
    folder.rename(target)
    logger.warning("%s is damaged (%s); moved it to %s and resume from an earlier checkpoint", folder, why, target)
    return target


_MANIFEST = "MANIFEST.json"


def _digest(path: Path) -> str:
    sha = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            sha.update(block)
    return sha.hexdigest()


#: Per run folder, a random id (not a secret) its first checkpoint made: a checkpoint's manifest
#: carries the HMAC of its file list under a key derived from the folder's id and the user's secret
#: key (:func:`key_file`, outside every run folder), so a checkpoint swapped in from outside
#: (another run folder's, or a crafted SB3 ``model.zip`` whose manifest was recomputed, even with
#: this file rewritten) is refused before anything unpickles it.
KEY_FILE = ".checkpoint_key"
#: The variable that names the user's secret key file (default ``$XDG_CONFIG_HOME/guardrl/checkpoint.key``).
KEY_ENV = "GUARDRL_KEY_FILE"


def key_file() -> Path:
    """Where the user's secret checkpoint key lives: ``$GUARDRL_KEY_FILE``, else
    ``$XDG_CONFIG_HOME/guardrl/checkpoint.key`` (``~/.config/...``). Made (0600) by the first
    checkpoint written; a node that cannot read it cannot resume (the run restarts, the same bits)."""
    if os.environ.get(KEY_ENV):
        return Path(os.environ[KEY_ENV]).expanduser()
    config = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(config) / "guardrl" / "checkpoint.key"


def _random_file(path: Path, create: bool) -> bytes | None:
    """The 32 random bytes at ``path``, made atomically (0600; the first writer's win) if ``create``."""
    if not path.exists():
        if not create:
            return None
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "wb") as f:
            f.write(os.urandom(32))
        try:
            os.link(tmp, path)
        except FileExistsError:
            pass
        finally:
            tmp.unlink()
    return path.read_bytes()


def _run_key(run_dir: Path, create: bool = False) -> bytes | None:
    """The run folder's signing key: HMAC of its id under the user's secret key (None if either is missing)."""
    folder_id = _random_file(Path(run_dir) / KEY_FILE, create)
    try:
        secret = _random_file(key_file(), create)
    except OSError as err:
        raise OSError(f"cannot make the checkpoint key {key_file()} ({err}); set {KEY_ENV} to a writable path") from None
    if folder_id is None or secret is None:
        return None
    return hmac.new(secret, b"guardrl checkpoint key\0" + folder_id, hashlib.sha256).digest()


def _signature(key: bytes, files: dict[str, Any]) -> str:
    return hmac.new(key, json.dumps(files, sort_keys=True).encode(), hashlib.sha256).hexdigest()


def _check_manifest(folder: Path) -> str | None:
    """None if ``folder`` matches its manifest and the manifest is the run's own (signed with
    the run folder's :data:`KEY_FILE`); "incomplete" if it has none; else what is wrong."""
    try:
        manifest = json.loads((folder / _MANIFEST).read_text())
    except FileNotFoundError:
        return "incomplete"
    except (ValueError, UnicodeDecodeError):
        return f"unreadable {folder / _MANIFEST}"
    if not isinstance(manifest, dict) or not isinstance(manifest.get("files"), dict):
        return f"{folder / _MANIFEST} is not a signed manifest (an older format, or not this run's)"
    key = _run_key(folder.parent)
    if key is None or not hmac.compare_digest(_signature(key, manifest["files"]), str(manifest.get("hmac", ""))):
        return (f"{folder / _MANIFEST} is not signed with this run folder's key (its id and {key_file()}): "
                "the checkpoint was not written here (copied in from outside), so it is not loaded")
    for name, want in manifest["files"].items():
        path = folder / name
        if not path.is_file():
            return f"{path} is missing"
        if path.stat().st_size != want["size"]:
            return f"{path} has {path.stat().st_size} bytes, the manifest says {want['size']}"
        if _digest(path) != want["sha256"]:
            return f"{path} does not match its SHA-256 in the manifest"
    return None


def replace_dir(staging: Path, final: Path) -> None:
    """Swap a fully written ``staging`` folder in for ``final``; a kill at any point leaves one
    complete folder (``final`` or ``final.old``) behind. The manifest of its files' sizes and
    SHA-256, signed with the run folder's key, is written last (atomically): a folder without one
    is incomplete."""
    files = sorted(p for p in staging.rglob("*") if p.is_file())
    listing = {str(p.relative_to(staging)): {"size": p.stat().st_size, "sha256": _digest(p)} for p in files}
    key = _run_key(final.parent, create=True)
    _atomic_write_text(staging / _MANIFEST, json.dumps({"files": listing, "hmac": _signature(key, listing)}, indent=1))
    old = final.with_name(final.name + ".old")
    if old.exists():
        shutil.rmtree(old)
    if final.exists():
        final.rename(old)
    staging.rename(final)
    if old.exists():
        shutil.rmtree(old)


def save_state(folder: Path, name: str, state: Any) -> None:
    """Write nested dicts/lists of numbers, strings and arrays as ``<name>.json`` + ``<name>.npz``
    (no pickle); :func:`load_state` reads them back (tuples come back as lists)."""
    import numpy as np

    arrays: dict[str, Any] = {}

    def split(obj: Any) -> Any:
        if isinstance(obj, np.ndarray) or type(obj).__module__ == "torch":
            key = f"a{len(arrays)}"
            arrays[key] = np.asarray(obj)
            return {"__array__": key}
        if isinstance(obj, dict):
            return {str(k): split(v) for k, v in obj.items()}
        if isinstance(obj, (list, tuple)):
            return [split(v) for v in obj]
        if isinstance(obj, np.generic):
            return obj.item()
        return obj

    text = json.dumps(split(state))
    np.savez(Path(folder) / f"{name}.npz", **arrays)
    (Path(folder) / f"{name}.json").write_text(text)


def load_state(folder: Path, name: str) -> Any:
    """What :func:`save_state` wrote (arrays as numpy arrays, loaded without pickle)."""
    import numpy as np

    with np.load(Path(folder) / f"{name}.npz", allow_pickle=False) as npz:
        arrays = {k: npz[k] for k in npz.files}

    def join(obj: Any) -> Any:
        if isinstance(obj, dict):
            return arrays[obj["__array__"]] if set(obj) == {"__array__"} else {k: join(v) for k, v in obj.items()}
        if isinstance(obj, list):
            return [join(v) for v in obj]
        return obj

    return join(json.loads((Path(folder) / f"{name}.json").read_text()))


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)
