"""What decides each stage's numbers: a run's identity and its stages' inputs, read from the stages' signatures.

Every output of the pipeline is a function of some sections of the config (and of its upstream
outputs). :mod:`guardrl.stages` states them once, as each stage's signature; :data:`DECIDED_BY`
is read from there. The workflow hands a job exactly those sections as its params (so that
changing one reruns the job, and nothing else does); two variants equal on a stage's sections
share that stage's output (``owner`` in ``common.smk``); a run folder records
:func:`run_identity` in its ``run.yaml``, and training, evaluation and ``guardrl supersede`` all
judge a folder by comparing that record with the config's (:func:`mismatch`, after
:func:`guardrl.config.upgrade_sections` reads an older record).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping

from guardrl.config import Config, ConfigError, upgrade_sections
from guardrl.stages import STAGES, decided_sections

__all__ = ["DECIDED_BY", "NOT_IN_IDENTITY", "TRAINED_BY", "VMAP_IDENTITY", "decided", "mismatch", "owner", "recorded",
           "resolved", "run_identity"]

#: Keys that change no number, so belong to no identity: how seeds are grouped into jobs, and how
#: often a run writes its resume checkpoint (a resumed run is bit-identical to an uninterrupted
#: one). Changing them reruns and refuses nothing finished. Except with ``train.seed_axis: vmap``,
#: where a seed's bits depend on how many seeds share its job: :data:`VMAP_IDENTITY` then joins
#: the identity. ``seed_axis: map`` is left out, so a run recorded before the key existed is the same run.
NOT_IN_IDENTITY = {"train": ("seeds_per_job", "seed_axis", "checkpoint_every")}
#: The keys of :data:`NOT_IN_IDENTITY` that are in the identity with ``train.seed_axis: vmap``.
VMAP_IDENTITY = ("seeds_per_job", "seed_axis")

#: Per stage, the config's sections (top-level keys) that decide its output, upstream ones
#: included: its signature's positional parameters (:func:`guardrl.stages.decided_sections`).
DECIDED_BY: dict[str, tuple[str, ...]] = {name: decided_sections(name) for name in STAGES}

#: What decides a training run: the env, the CBF, SAC and the training schedule.
TRAINED_BY = DECIDED_BY["train"]


def resolved(cfg: Config) -> dict[str, Any]:
    """The config as a plain dict without :data:`NOT_IN_IDENTITY`."""
    return _without_unidentified(cfg.to_dict())


def _without_unidentified(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` (a config or a recorded identity) without the keys of :data:`NOT_IN_IDENTITY`."""
    vmap = isinstance(data.get("train"), dict) and data["train"].get("seed_axis") == "vmap"
    out = dict(data)
    for section, keys in NOT_IN_IDENTITY.items():
        if isinstance(out.get(section), dict):
            drop = [k for k in keys if not (vmap and k in VMAP_IDENTITY)]
            out[section] = {k: v for k, v in out[section].items() if k not in drop}
    return out


def decided(cfg: Config, stage: str) -> dict[str, Any]:
    """The sections of ``cfg`` that decide ``stage`` (:data:`DECIDED_BY`), resolved."""
    names = decided_sections(stage)
    full = resolved(cfg)
    return {name: full[name] for name in names}


def owner(variants: Mapping[str, Config], stage: str, variant: str) -> str:
    """The variant whose folder holds ``variant``'s output of ``stage``: the first of ``variants``
    (a scale's variant configs, base first) whose sections deciding ``stage`` equal its own."""
    mine = decided(variants[variant], stage)
    return next(v for v, c in variants.items() if decided(c, stage) == mine)


def run_identity(cfg: Config, method: str, seed: int) -> dict[str, Any]:
    """What determines one training run (recorded in, and checked against, its folder's ``run.yaml``)."""
    from guardrl.methods import method_names

    if method not in method_names():
        raise ConfigError(f"unknown method {method!r}; expected one of {list(method_names())}")
    return {"method": method, "seed": int(seed), **decided(cfg, "train")}


def recorded(run_dir: str | Path) -> dict[str, Any] | None | str:
    """A run folder's recorded identity in today's layout; None if it has no ``run.yaml``,
    ``"unreadable"`` if it is not a YAML mapping."""
    import yaml

    path = Path(run_dir) / "run.yaml"
    if not path.exists():
        return None
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError, UnicodeDecodeError):
        return "unreadable"
    return _without_unidentified(upgrade_sections(data)) if isinstance(data, dict) else "unreadable"


def mismatch(recorded_identity: Any, wanted: Any, prefix: str = "") -> list[str]:
    """One line per key where a recorded identity differs from the wanted one (empty: the same run)."""
    if isinstance(recorded_identity, dict) and isinstance(wanted, dict):
        out = []
        for key in sorted(set(recorded_identity) | set(wanted), key=str):
            out += mismatch(recorded_identity.get(key, "<absent>"), wanted.get(key, "<absent>"), f"{prefix}{key}.")
        return out
    return [] if recorded_identity == wanted else [f"{prefix[:-1]}: {recorded_identity!r} in the folder, {wanted!r} asked"]
