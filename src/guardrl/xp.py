"""The array namespace of the shared pure functions: NumPy, or ``jax.numpy`` for jax arrays.

The environment's step, events and reset tests (:mod:`guardrl.env`), the unicycle step
(:mod:`guardrl.dynamics`), the CBF's closed form (:mod:`guardrl.cbf`) and the methods'
:func:`guardrl.methods.guard` are written once, with array functions that NumPy and
``jax.numpy`` share and no in-place updates. Called with NumPy arrays (the gymnasium env,
SB3, the vectorized backend, evaluation) they compute with NumPy exactly as before; called
with jax arrays or inside ``jax.jit`` (the ``jax`` backend) the same lines trace to XLA.

A two-line test of the arrays' type, not ``array-api-compat``: every function used here has
the same name and meaning in both namespaces, so there is nothing to adapt, and guardrl does
not import jax unless the jax backend runs.
"""

from __future__ import annotations

import sys
from types import ModuleType
from typing import Any

import numpy as np

__all__ = ["is_numpy", "namespace"]


def _is_jax(x: Any) -> bool:
    jax = sys.modules.get("jax")  # a jax array exists only once jax has been imported
    return jax is not None and isinstance(x, jax.Array)


def namespace(*arrays: Any) -> ModuleType:
    """``jax.numpy`` if any of ``arrays`` is a jax array (a tracer included), else ``numpy``."""
    if any(_is_jax(a) for a in arrays):
        import jax.numpy as jnp

        return jnp
    return np


def is_numpy(xp: ModuleType) -> bool:
    """Whether ``xp`` is NumPy (eager: data-dependent checks and branches are allowed)."""
    return xp is np
