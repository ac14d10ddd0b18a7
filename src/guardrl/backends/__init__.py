"""Training backends behind one small interface (:class:`~guardrl.backends.common.Learner`).

``sb3`` is stable-baselines3's SAC, one seed per process: the reference. ``vectorized`` is
the same algorithm for N seeds of one method in one process (networks stacked along a seed
axis); ``jax`` is it again as one compiled JAX program (the whole loop, env and CBF included,
``vmap``-ped over seeds). All write the same run folders, with SB3 ``SACPolicy`` snapshots that evaluation,
values and export read. :func:`guardrl.train.train_seeds` drives either.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from guardrl.backends.common import Backend

__all__ = ["BACKENDS", "backend"]

#: Backend name -> module path of its :class:`~guardrl.backends.common.Learner` class.
BACKENDS = {"sb3": "guardrl.backends.sb3:SB3Learner", "vectorized": "guardrl.backends.vectorized:VecSACLearner",
            "jax": "guardrl.backends.jax_sac:JaxSACLearner"}


def backend(name: str) -> "type[Backend]":
    """The learner class of a backend name (imported on demand)."""
    import importlib

    try:
        module, cls = BACKENDS[name].split(":")
    except KeyError:
        raise ValueError(f"unknown backend {name!r}; expected one of {list(BACKENDS)}") from None
    return getattr(importlib.import_module(module), cls)
