"""Unicycle kinematics as a pure, batched function (the env and batched rollouts share it)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from guardrl.xp import namespace

__all__ = ["unicycle_step", "wrap_angle"]


def wrap_angle(angle: ArrayLike) -> NDArray:
    """Wrap angles to ``[-pi, pi)``."""
    xp = namespace(angle)
    return (xp.asarray(angle, dtype=xp.float64) + np.pi) % (2 * np.pi) - np.pi


def unicycle_step(pose: ArrayLike, v: ArrayLike, omega: ArrayLike, dt: float) -> NDArray:
    """One forward-Euler step of ``x' = v cos th, y' = v sin th, th' = omega``.

    ``pose`` is ``(..., 3)``; ``v`` and ``omega`` broadcast against ``pose[..., 0]``. The
    heading is wrapped to ``[-pi, pi)``. NumPy or jax arrays (:mod:`guardrl.xp`).
    """
    xp = namespace(pose, v, omega)
    pose = xp.asarray(pose, dtype=xp.float64)
    x, y, th = pose[..., 0], pose[..., 1], pose[..., 2]
    return xp.stack(
        [x + v * xp.cos(th) * dt, y + v * xp.sin(th) * dt, wrap_angle(th + xp.asarray(omega) * dt)],
        axis=-1,
    )
