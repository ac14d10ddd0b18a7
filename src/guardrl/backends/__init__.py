"""Training backends behind one small interface (:class:`~guardrl.backends.common.Learner`).

``sb3`` is stable-baselines3's SAC, one seed per process: the reference. ``vectorized`` is
the same algorithm for N seeds of one method in one process (networks stacked along a seed
axis); ``jax`` is it again as one compiled JAX program (the whole loop, env and CBF included,
``vmap``-ped over seeds). All write the same run folders, with SB3 ``SACPolicy`` snapshots that evaluation,
values and export read. :func:`guardrl.train.train_seeds` drives either.

:data:`BACKENDS` is the one place a backend is named: the config schema's enum, the workflow's
training jobs (one per seed, or chunks of ``train.seeds_per_job`` seeds) and the SLURM runtime
read it. Adding a backend is a module with its learner class and an entry here (the tests add
a fake one to the mapping itself).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from guardrl.backends.common import Backend

__all__ = ["BACKENDS", "BackendSpec", "backend", "backend_names", "backend_spec"]


@dataclass(frozen=True)
class BackendSpec:
    """One training backend."""

    name: str
    """Its name, as in configs (``train.backend``)."""
    learner: str
    """``module:Class`` of its :class:`~guardrl.backends.common.Backend` (imported on demand)."""
    max_seeds: int | None
    """Seeds one process trains at once: 1 (a workflow job per seed), or None (chunks of ``train.seeds_per_job``)."""
    planned_steps_per_s: float
    """Seed-steps per second per core the SLURM runtime plans for: about half of what
    ``bench/training_throughput.py`` measured at SB3's [256, 256] networks, so a slower node
    still finishes (twice that on a retry)."""
    framework: str = "torch"
    """The array framework it computes with, "torch" or "jax": which ``train.device`` names it
    accepts (torch: "cpu", "cuda[:N]", "mps"; jax: "cpu", "cuda[:N]") and how one is looked for."""


#: The backends, by name; the config's default (``train.backend``) is the first.
BACKENDS: dict[str, BackendSpec] = {
    b.name: b
    for b in (
        BackendSpec("sb3", "guardrl.backends.sb3:SB3Learner", max_seeds=1, planned_steps_per_s=40),  # ~75 measured
        BackendSpec("vectorized", "guardrl.backends.vectorized:VecSACLearner", max_seeds=None,
                    planned_steps_per_s=70),  # ~140 at 10 seeds
        BackendSpec("jax", "guardrl.backends.jax_sac:JaxSACLearner", max_seeds=None, planned_steps_per_s=70,
                    framework="jax"),
    )
}


def backend_names() -> tuple[str, ...]:
    """The names of the registered backends, in registry order."""
    return tuple(BACKENDS)


def backend_spec(name: str) -> BackendSpec:
    """The :class:`BackendSpec` of a backend name."""
    try:
        return BACKENDS[name]
    except KeyError:
        raise ValueError(f"unknown backend {name!r}; expected one of {list(BACKENDS)}") from None


def backend(name: str) -> "type[Backend]":
    """The learner class of a backend name (imported on demand)."""
    import importlib

    module, cls = backend_spec(name).learner.split(":")
    return getattr(importlib.import_module(module), cls)
