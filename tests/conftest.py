"""Shared fixtures: seeded random CBF states of every kind (feasible, boundary, infeasible)."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from guardrl.cbf import CBFParams, barrier_gradient, shifted_point


#: A run of a thousand steps with tiny networks: seconds to train, with snapshots and checkpoints.
TINY = {
    "env": {"max_steps": 150},
    "sac": {"net_arch": [16, 16], "learning_starts": 50, "batch_size": 32, "buffer_size": 5000},
    "train": {"total_steps": 1000, "eval_every": 200, "checkpoint_every": 200},
    "evaluation": {"episodes": 3},
    "values": {"grid": 6, "fractions": [0.2, 1.0]},
}


def tiny(backend: str = "sb3", **sections) -> dict:
    """:data:`TINY` on ``backend``, with some sections' keys replaced."""
    out = {k: dict(v) for k, v in TINY.items()}
    out["train"]["backend"] = backend
    for name, values in sections.items():
        out[name] = {**out.get(name, {}), **values}
    return out


def random_states(n: int, seed: int, params: CBFParams = CBFParams()) -> dict[str, np.ndarray]:
    """``n`` states: a third anywhere near the obstacle, a third exactly on h = 0, a third deep inside."""
    rng = np.random.default_rng(seed)
    pose = np.c_[rng.uniform(-0.75, 0.75, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    k = n // 3
    # Anywhere within about a metre of the obstacle.
    obstacle = pose[:, :2] + rng.normal(0.0, 0.4, (n, 2))
    # Boundary: the obstacle at exactly delta + eps from the shifted point.
    bearing = rng.uniform(-np.pi, np.pi, k)
    obstacle[k : 2 * k] = shifted_point(pose[k : 2 * k], params) + params.zone_radius * np.c_[
        np.cos(bearing), np.sin(bearing)
    ]
    # Deep inside the zone, where many states have no safe action in the box. Within a few
    # micrometres of the shifted point h_dot hardly depends on the controls and no two
    # solvers can agree on the tie; test_degenerate_obstacle_on_the_shifted_point covers it.
    radius = rng.uniform(1e-3, params.zone_radius, n - 2 * k)
    bearing = rng.uniform(-np.pi, np.pi, n - 2 * k)
    obstacle[2 * k :] = shifted_point(pose[2 * k :], params) + radius[:, None] * np.c_[
        np.cos(bearing), np.sin(bearing)
    ]
    omega_rl = rng.uniform(-1.2 * params.omega_max, 1.2 * params.omega_max, n)
    return {"pose": pose, "obstacle": obstacle, "omega_rl": omega_rl}


@pytest.fixture(scope="session")
def states_10k() -> dict[str, np.ndarray]:
    return random_states(10_000, seed=20261213)


def box_max(pose, obstacle, params: CBFParams = CBFParams()) -> tuple[np.ndarray, np.ndarray]:
    """``(h, max over the box of h_dot + gamma h)``: feasible exactly where the second is >= 0."""
    h, a_v, a_w = barrier_gradient(pose, obstacle, params)
    best = np.maximum(a_v * params.v_min, a_v * params.v_des) + np.abs(a_w) * params.omega_max
    return h, best + params.gamma * h


def kill_at_first_checkpoint(cmd: list[str], run_dir: Path, sig: int, timeout: float = 120) -> None:
    """Start ``cmd``, and send it ``sig`` as soon as ``run_dir`` holds a resume checkpoint."""
    from guardrl.checkpoints import latest_checkpoint

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + timeout
    while latest_checkpoint(run_dir) is None and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(sig)
    proc.wait(timeout=30)
