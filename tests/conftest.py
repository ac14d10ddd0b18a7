"""Shared fixtures: seeded random CBF states of every kind (feasible, boundary, infeasible)."""

from __future__ import annotations

import guardrl  # noqa: F401  (first: it holds the numerical libraries to one instruction set as they load)

import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from guardrl.cbf import CBFParams, barrier_gradient, shifted_point
from guardrl.config import EnvConfig

# One torch thread, as every training job runs (sac.torch_threads): on a machine whose other
# core is busy, torch's second thread waits on it, and SB3's [256, 256] update ran 50x slower
# with two threads than with one (measured: 20 updates in 22.4 s against 0.46 s).
import torch  # noqa: E402

torch.set_num_threads(1)

# The tests' checkpoints are signed with a key of their own, not the user's (guardrl.run_folder.key_file).
import os  # noqa: E402
import tempfile  # noqa: E402

os.environ.setdefault("GUARDRL_KEY_FILE", str(Path(tempfile.gettempdir()) / "guardrl-tests" / "checkpoint.key"))


def pytest_addoption(parser):
    parser.addoption("--renew-golden", action="store_true",
                     help="rewrite the golden bits (tests/data/golden.json, the stored evaluation rows) "
                          "instead of checking them: only where a change of arithmetic is intended")


@pytest.fixture
def renew_golden(request) -> bool:
    """Whether this run rewrites the golden bits instead of checking them (``--renew-golden``)."""
    return bool(request.config.getoption("--renew-golden"))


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


def random_states(n: int, seed: int, params: CBFParams = CBFParams(), box: EnvConfig = EnvConfig()) -> dict[str, np.ndarray]:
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
    omega_rl = rng.uniform(-1.2 * box.omega_max, 1.2 * box.omega_max, n)
    return {"pose": pose, "obstacle": obstacle, "omega_rl": omega_rl}


@pytest.fixture(scope="session")
def states_10k() -> dict[str, np.ndarray]:
    return random_states(10_000, seed=20261213)


def box_max(pose, obstacle, params: CBFParams = CBFParams(), box: EnvConfig = EnvConfig()) -> tuple[np.ndarray, np.ndarray]:
    """``(h, max over the box of h_dot + gamma h)``: feasible exactly where the second is >= 0."""
    h, a_v, a_w = barrier_gradient(pose, obstacle, params)
    best = np.maximum(a_v * box.v_min, a_v * box.v_des) + np.abs(a_w) * box.omega_max
    return h, best + params.gamma * h


def kill_at_first_checkpoint(cmd: list[str], run_dir: Path, sig: int, timeout: float = 120) -> None:
    """Start ``cmd``, and send it ``sig`` as soon as ``run_dir`` holds a resume checkpoint."""
    from guardrl.run_folder import latest_checkpoint

    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + timeout
    while latest_checkpoint(run_dir) is None and proc.poll() is None and time.time() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the run finished before it could be killed"
    proc.send_signal(sig)
    proc.wait(timeout=30)


# -- SB3's own SAC, the reference the stacked backends are checked against ----------------------


def sb3_model(cfg, seed: int):
    """SB3's ``SAC`` on the training env, with the config's SAC settings and no logging output."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import configure
    from stable_baselines3.common.vec_env import DummyVecEnv

    from guardrl.wrappers import make_training_env

    wrapper = make_training_env(cfg, "sac")
    s = cfg.sac
    model = SAC("MlpPolicy", DummyVecEnv([lambda: wrapper]), seed=seed, learning_rate=s.learning_rate,
                batch_size=s.batch_size, tau=s.tau, gamma=s.gamma, policy_kwargs={"net_arch": list(s.net_arch)})
    model.set_logger(configure(None, []))
    return model


def sb3_moments(module, optimizer, prefix: str, moment: str) -> dict:
    """An SB3 optimiser's Adam ``moment`` of each of ``module``'s parameters, by SB3 state-dict name."""
    return {f"{prefix}.{name}": optimizer.state[p][moment] for name, p in module.named_parameters()
            if p in optimizer.state}


def sb3_update_batches(n: int, batch: int, updates: int, seed: int = 0):
    """``updates`` random minibatches of ``n`` seeds in float64: obs, actions, rewards, next_obs, dones
    (each ``(n, B, d)``) and the noise of the current and next observations."""
    rng = np.random.default_rng(seed)
    for _ in range(updates):
        f = lambda *shape: rng.standard_normal((n, batch, *shape))  # noqa: E731
        obs, next_obs, noise, noise_next = f(4), f(4), f(1), f(1)
        actions = rng.uniform(-1, 1, (n, batch, 1))
        rewards = f(1)
        dones = (rng.random((n, batch, 1)) < 0.1).astype(np.float64)
        yield obs, actions, rewards, next_obs, dones, noise, noise_next


def sb3_stepper(model, monkeypatch):
    """A function that runs one ``model.train`` iteration (model in float64) on a given seed-0
    minibatch and noise, and returns SB3's logged losses."""
    import torch
    from stable_baselines3.common.type_aliases import ReplayBufferSamples

    model.policy.double()
    model.log_ent_coef.data = model.log_ent_coef.data.double()
    pending: list = []

    def rsample(self, sample_shape=torch.Size()):  # SB3's Normal.rsample, with our noise
        return self.loc + pending.pop(0) * self.scale

    monkeypatch.setattr(torch.distributions.Normal, "rsample", rsample)
    # SB3 casts observations to float32 before its networks; keep them float64 here
    monkeypatch.setattr("stable_baselines3.common.policies.preprocess_obs", lambda obs, *a, **k: obs)

    def step(obs, actions, rewards, next_obs, dones, noise, noise_next) -> dict[str, float]:
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float64)  # noqa: E731
        batch = ReplayBufferSamples(t(obs), t(actions), t(next_obs), t(dones), t(rewards))
        monkeypatch.setattr(model.replay_buffer, "sample", lambda *a, **k: batch)
        pending[:] = [t(noise), t(noise_next)]
        model.train(gradient_steps=1, batch_size=len(obs))
        assert not pending
        logged = model.logger.name_to_value
        return {key: logged[f"train/{key}"] for key in ("critic_loss", "actor_loss", "ent_coef", "ent_coef_loss")}

    return step


def train_interrupted(cfg, method: str, seeds: list[int], dirs: list, monkeypatch, after: int = 600) -> None:
    """Train as ``train_seeds`` does, stopped (KeyboardInterrupt) once a learner is asked past
    step ``after``: what the snapshots and checkpoints up to there look like after a Ctrl-C."""
    from guardrl.backends import backend as learner_class
    from guardrl.train import train_seeds

    learner = learner_class(cfg.train.backend)
    real_learn = learner.learn

    def learn(self, until, bar=None):
        if until > after:
            raise KeyboardInterrupt
        return real_learn(self, until, bar)

    monkeypatch.setattr(learner, "learn", learn)
    with pytest.raises(KeyboardInterrupt):
        train_seeds(cfg, method, seeds, dirs, progress=False)
    monkeypatch.setattr(learner, "learn", real_learn)


def ten_starts_on_the_simulated_limo(session, policy: Path, mode: str, out: Path, label: str) -> list[Path]:
    """The trajectory figure's starts through a ROS session's simulated Limo and policy node (either
    ROS): each run ends with a stop reason, none enters the obstacle with the CBF, and at least 9
    of 10 outcomes agree with the in-process plant runs from the same starts (printed with -s)."""
    import time

    from guardrl.config_loader import from_dict
    from guardrl.node_runner import simulated_runs
    from guardrl.onboard import NumpyActor
    from guardrl.recordings import read_recording, recordings_table
    from guardrl.trajectories import plant_trajectories, start_poses

    cfg = from_dict({})
    starts = start_poses(cfg)
    t0 = time.monotonic()
    bags = simulated_runs(session, policy, starts, cbf=mode == "with_cbf", out=out)
    wall = time.monotonic() - t0
    recs = [read_recording(b) for b in bags]
    assert all(r.stop_reason in ("goal_reached", "left_arena", "time_limit") for r in recs), [r.stop for r in recs]
    table = recordings_table(recs, cfg.env.collision_distance, cfg.env.goal_distance)
    robot = table.groupby("start")["outcome"].first()
    plant = plant_trajectories(NumpyActor.load(policy).predict, cfg, mode, seed=0).groupby("start")["outcome"].first()
    agree = int((robot == plant).sum())
    print(f"\n{label}, {mode}: outcomes {robot.tolist()}, in-process plant {plant.tolist()}: "
          f"{agree}/10 agree; {wall:.0f} s wall")
    if mode == "with_cbf":
        assert (robot != "hit").all()
    assert agree >= 9
    for r in recs:  # every tick sent a finite twist; the first poses are the starts
        assert len(r.commands) >= len(r.poses) and np.isfinite(r.commands).all()
        assert r.meta["mode"] == mode
    np.testing.assert_allclose([r.poses[0, 1:3] for r in recs], starts[:, :2], atol=0.05)
    return bags


def toy_checkout(root: Path, scale: dict | None = None, made: tuple[str, ...] = ("base",)) -> tuple[Path, Path]:
    """A scale file (``toy.yaml``: ``scale`` merged over a small one with a budget point ``t2k``, a key
    set to None dropped) and
    finished, consistent variants of it under ``root`` (``made``): run folders with snapshots and
    manifests, per-seed tables, and the tables the workflow derives from them. Returns (the
    scale files' folder, base's folder)."""
    import json

    import pandas as pd
    import yaml

    from guardrl.analysis.derive import claims_table, eval_tables, value_table
    from guardrl.run_folder import OUTPUTS_MANIFEST, outputs_manifest, snapshot_path
    from guardrl.evaluate import COLUMNS
    from guardrl.identity import run_identity
    from guardrl.layout import Layout, T
    from guardrl.config_loader import load_config

    configs = root / "config"
    configs.mkdir(parents=True)
    (configs / "toy.yaml").write_text(yaml.safe_dump({k: v for k, v in {
        "scale": "toy", "methods": ["cbf_decay", "cbf_filter"], "seeds": [0, 1],
        "train": {"total_steps": 1000, "eval_every": 200, "checkpoint_every": 1000},
        "values": {"grid": 2, "fractions": [0.2, 1.0]},
        "variants": {"t2k": {"train": {"total_steps": 2000, "eval_every": 400, "checkpoint_every": 2000}}},
        "budgets": ["base", "t2k"], **(scale or {})}.items() if v is not None}))
    layout, rng = Layout("toy"), np.random.default_rng(0)
    for variant in made:
        cfg = load_config(configs / "toy.yaml").variant(variant)
        for m in cfg.methods:
            for s in cfg.seeds:
                run = root / layout.run_dir(variant, m, s)
                run.mkdir(parents=True)
                (run / "run.yaml").write_text(yaml.safe_dump(run_identity(cfg, m, s), sort_keys=False))
                (run / "provenance.json").write_text(json.dumps([{"git_commit": "a" * 40, "git_dirty": False,
                                                                  "kernels": {"pinned": True}}]))
                (run / "train_log.csv").write_text("step,return\n200,1.0\n")
                for step in cfg.snapshot_steps():
                    snapshot_path(run, step).parent.mkdir(parents=True, exist_ok=True)
                    snapshot_path(run, step).write_bytes(rng.bytes(64))
                (run / "done.json").write_text("{}")
                (run / OUTPUTS_MANIFEST).write_text(json.dumps(outputs_manifest(run, cfg.snapshot_steps())))
                rows = [{c: 0 for c in COLUMNS} | {"method": m, "seed": s, "step": step, "mode": mode, "episode": k,
                                                   "return": float(rng.normal(5, 3)), "length": 100,
                                                   "goal_reached": bool(rng.integers(0, 2)), "out_of_arena": False}
                        for step in cfg.snapshot_steps() for mode in ("with_cbf", "without_cbf") for k in range(3)]
                (root / layout.eval_csv(variant, m, s)).parent.mkdir(parents=True, exist_ok=True)
                pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(root / layout.eval_csv(variant, m, s), index=False)
                cells = [{"method": m, "seed": s, "step": step, "facing": f, "x": x, "y": 0.0, "in_obstacle": False,
                          "in_collision": False, "value": float(rng.normal())}
                         for step in cfg.value_steps() for f in ("obstacle", "goal") for x in (-0.5, 0.5)]
                (root / layout.values_csv(variant, m, s)).parent.mkdir(parents=True, exist_ok=True)
                pd.DataFrame(cells).to_csv(root / layout.values_csv(variant, m, s), index=False)
        tables = root / layout.table(variant, "")
        tables.mkdir(parents=True)
        traj = root / layout.table(variant, T.traj_without_cbf)
        pd.DataFrame([{"method": m, "seed": 0, "plant": plant, "mode": "without_cbf", "start": 0, "t": k, "x": 0.1 * k,
                       "y": 0.5, "theta": 0.0, "outcome": "goal"}
                      for m in cfg.methods for plant in ("sim", "real") for k in range(2)]).to_csv(traj, index=False)
        ev = [root / layout.eval_csv(variant, m, s) for m in cfg.methods for s in cfg.seeds]
        eval_tables(ev)[1].to_csv(root / layout.table(variant, T.eval_summary), index=False)
        vals = {m: [root / layout.values_csv(variant, m, s) for s in cfg.seeds] for m in cfg.methods}
        for m, ps in vals.items():
            value_table(ps).to_csv(root / layout.table(variant, T.values.format(method=m)), index=False)
        claims, _ = claims_table(ev, [p for ps in vals.values() for p in ps], traj, cfg.train.total_steps)
        claims.to_csv(root / layout.table(variant, T.claims), index=False)
    sweep = root / "docs" / "budget_sweep.csv"
    sweep.parent.mkdir()
    pd.DataFrame({"scale": ["toy"], "variant": ["t2k"], "total_steps": [2000], "id": ["F1a"], "rules": ["round three"]}
                 ).to_csv(sweep, index=False)
    return configs, root / "results" / "toy" / "base"
