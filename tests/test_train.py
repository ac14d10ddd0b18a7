from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from guardrl.run_folder import RunConfigMismatch, latest_checkpoint, snapshot_path
from guardrl.config import ConfigError
from guardrl.config_loader import from_dict
from guardrl.identity import run_identity
from guardrl.evaluate import COLUMNS, evaluate_run
from guardrl.train import train, train_seeds
from guardrl.wrappers import make_training_env
from guardrl.values import grid_states, run_values

from conftest import kill_at_first_checkpoint, tiny

TINY = tiny("sb3")


@pytest.fixture(scope="module")
def cfg():
    return from_dict(TINY)


@pytest.fixture(scope="module")
def config_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "tiny.yaml"
    path.write_text(yaml.safe_dump(TINY))
    return path


@pytest.fixture(scope="module")
def reference_run(cfg, tmp_path_factory):
    """An uninterrupted tiny cbf_decay run."""
    return train(cfg, "cbf_decay", 3, tmp_path_factory.mktemp("runs") / "ref", progress=False)


def weights(path: Path) -> dict[str, torch.Tensor]:
    return torch.load(path, weights_only=True)["state_dict"]


def assert_same_snapshots(a: Path, b: Path, steps: list[int]) -> None:
    for step in steps:
        wa, wb = weights(snapshot_path(a, step)), weights(snapshot_path(b, step))
        assert wa.keys() == wb.keys()
        for key in wa:
            assert torch.equal(wa[key], wb[key]), f"step {step}: {key} differs"


def test_run_folder_contents(reference_run, cfg):
    assert yaml.safe_load((reference_run / "run.yaml").read_text()) == run_identity(cfg, "cbf_decay", 3)
    prov = (reference_run / "provenance.json").read_text()
    assert "stable_baselines3" in prov and "torch" in prov and "command" in prov
    for step in cfg.snapshot_steps():
        assert snapshot_path(reference_run, step).exists()
    assert latest_checkpoint(reference_run) is None  # a finished run drops its resume state


def test_snapshots_change_as_training_goes(reference_run):
    first, last = weights(snapshot_path(reference_run, 200)), weights(snapshot_path(reference_run, 1000))
    assert any(not torch.equal(first[k], last[k]) for k in first)


def test_same_seed_same_snapshots_and_tables(reference_run, cfg, tmp_path):
    again = train(cfg, "cbf_decay", 3, tmp_path / "again", progress=False)
    assert_same_snapshots(reference_run, again, cfg.snapshot_steps())
    pd.testing.assert_frame_equal(evaluate_run(reference_run, cfg, progress=False),
                                  evaluate_run(again, cfg, progress=False))


def test_another_seed_differs(reference_run, cfg, tmp_path):
    other = train(cfg, "cbf_decay", 4, tmp_path / "other", progress=False)
    a, b = weights(snapshot_path(reference_run, 1000)), weights(snapshot_path(other, 1000))
    assert any(not torch.equal(a[k], b[k]) for k in a)


@pytest.mark.parametrize("sig", [signal.SIGKILL, pytest.param(signal.SIGTERM, marks=pytest.mark.slow)])
def test_killed_run_resumes_to_the_same_snapshots(reference_run, cfg, config_file, tmp_path, sig):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "guardrl.cli", "train", "--method", "cbf_decay", "--seed", "3",
           "--config", str(config_file), "--out", str(out), "--quiet"]
    kill_at_first_checkpoint(cmd, out, sig)
    assert not snapshot_path(out, 1000).exists()
    resumed_from = latest_checkpoint(out)
    assert resumed_from is not None
    subprocess.run(cmd, check=True, timeout=300)
    assert len(yaml.safe_load((out / "run.yaml").read_text())) > 0
    assert_same_snapshots(reference_run, out, cfg.snapshot_steps())
    pd.testing.assert_frame_equal(evaluate_run(reference_run, cfg, progress=False),
                                  evaluate_run(out, cfg, progress=False))
    pd.testing.assert_frame_equal(pd.read_csv(reference_run / "train_log.csv"), pd.read_csv(out / "train_log.csv"))


def test_sb3_training_log(reference_run, cfg):
    from guardrl.backends.common import TRAIN_LOG_COLUMNS

    log = pd.read_csv(reference_run / "train_log.csv")
    assert tuple(log.columns) == TRAIN_LOG_COLUMNS and len(log) >= 1000 // cfg.env.max_steps
    assert log["step"].is_monotonic_increasing and log["length"].sum() <= 1000
    assert ((log["length"] == cfg.env.max_steps) | log["goal_reached"]).all()  # truncated, or reached the goal
    np.testing.assert_array_equal(log["return"], 10 * log["goal_reached"] - 10 * log["collision_steps"])
    assert (log["beta"].diff().dropna() < 0).all()


def test_restart_with_another_config_is_refused(reference_run, cfg):
    changed = from_dict({**TINY, "cbf": {"gamma": 2.0}})
    before = {p: p.stat().st_mtime_ns for p in reference_run.rglob("*") if p.is_file() and p.name != ".lock"}
    with pytest.raises(RunConfigMismatch, match="cbf.gamma"):
        train(changed, "cbf_decay", 3, reference_run, progress=False)
    with pytest.raises(RunConfigMismatch, match="method"):
        train(cfg, "sac", 3, reference_run, progress=False)
    after = {p: p.stat().st_mtime_ns for p in reference_run.rglob("*") if p.is_file() and p.name != ".lock"}
    assert before == after


def test_cli_refuses_a_mismatch_with_a_clear_message(reference_run, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**TINY, "sac": {**TINY["sac"], "gamma": 0.9}}))
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "train", "--method", "cbf_decay", "--seed", "3",
                          "--config", str(bad), "--out", str(reference_run)], capture_output=True, text=True)
    assert res.returncode == 2 and "sac.gamma" in res.stderr


def test_cli_names_a_bad_config_key_before_training(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({"train": {"totl_steps": 10}}))
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "train", "--method", "sac", "--seed", "0",
                          "--config", str(bad), "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert res.returncode == 2 and "totl_steps" in res.stderr
    assert not (tmp_path / "run").exists()


def test_evaluation_table_schema(reference_run, cfg):
    table = evaluate_run(reference_run, cfg, progress=False)
    pd.testing.assert_frame_equal(table, evaluate_run(reference_run, cfg, progress=False))  # twice, same table
    assert tuple(table.columns) == COLUMNS
    assert len(table) == len(cfg.snapshot_steps()) * 2 * cfg.evaluation.episodes
    assert set(table["mode"]) == {"with_cbf", "without_cbf"}
    assert table["zone_share"].between(0, 1).all() and (table["length"] >= 1).all()
    assert (table["length"] <= cfg.env.max_steps).all()
    with_cbf = table[table["mode"] == "with_cbf"]
    assert (with_cbf["collision_steps"] == 0).all()  # the filter holds at deployment
    # return is the env's reward only: goal +10 and -10 per collision step, nothing else
    np.testing.assert_array_equal(table["return"], 10 * table["goal_reached"] - 10 * table["collision_steps"])


def test_evaluation_needs_a_finished_run(cfg, tmp_path):
    longer = from_dict({**TINY, "train": {"total_steps": 2000, "eval_every": 200, "checkpoint_every": 200}})
    run = train(cfg, "sac", 0, tmp_path / "short", progress=False)
    for name in ("outputs.json", "done.json"):  # as a run of the longer config still training
        (run / name).unlink()
    (run / "run.yaml").write_text(yaml.safe_dump(run_identity(longer, "sac", 0)))
    with pytest.raises(FileNotFoundError, match="2000"):
        evaluate_run(run, longer, progress=False)


def test_critic_grid_shape_and_facing(reference_run, cfg):
    table = run_values(reference_run, cfg)
    n = cfg.values.grid
    assert len(table) == n * n * len(cfg.snapshot_steps()) * 2  # every snapshot, facing obstacle and goal
    assert sorted(table["step"].unique()) == cfg.snapshot_steps() and set(table["facing"]) == {"obstacle", "goal"}
    assert np.isfinite(table["value"]).all()
    np.testing.assert_array_equal(table["value"], np.minimum(table["q1"], table["q2"]))
    for facing, target in (("obstacle", cfg.values.obstacle), ("goal", cfg.values.goal)):
        grid = grid_states(cfg, facing)
        heading = np.c_[np.cos(grid["theta"]), np.sin(grid["theta"])]
        to_target = np.c_[target[0] - grid["x"], target[1] - grid["y"]]
        to_target /= np.linalg.norm(to_target, axis=1, keepdims=True)
        np.testing.assert_allclose(np.sum(heading * to_target, axis=1), 1.0, atol=1e-12)
        assert grid["in_obstacle"].any() and not grid["in_obstacle"].all()  # kept, and flagged
    mid = table[table["step"] == 1000]
    assert not np.allclose(mid.loc[mid["facing"] == "goal", "value"], mid.loc[mid["facing"] == "obstacle", "value"])
    centres = np.sort(grid["x"].unique())
    np.testing.assert_allclose(centres, np.linspace(-0.75, 0.75, n + 1)[:-1] + 0.75 / n)


def test_replay_buffer_holds_the_policys_action(cfg):
    """In cbf_filter the applied omega differs from the policy's in the zone; the buffer keeps the policy's."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.vec_env import DummyVecEnv

    wrapper = make_training_env(cfg, "cbf_filter")
    asked, applied = [], []

    env = DummyVecEnv([lambda: wrapper])
    model = SAC("MlpPolicy", env, learning_starts=3000, seed=0, policy_kwargs={"net_arch": [8]}, verbose=0)
    original_step = wrapper.step

    def spy(action):
        out = original_step(action)
        asked.append(out[4]["omega_rl"])
        applied.append(out[4]["omega"])
        return out

    wrapper.step = spy
    model.learn(3000)
    stored = model.replay_buffer.actions[:3000, 0, 0] * 0.7  # SB3 stores actions scaled to [-1, 1]
    np.testing.assert_allclose(stored, asked, atol=1e-6)
    assert np.max(np.abs(np.array(applied) - np.array(asked))) > 1e-3  # the filter did act


@pytest.mark.parametrize("backend", ["sb3", "vectorized", "jax"])
@pytest.mark.parametrize("seed", [1099511627776, -1])
def test_a_bad_seed_is_refused_before_any_folder(backend, seed, tmp_path):
    """Every way in (the CLI's --seed, train_seeds) applies the config's rule for seeds (issue 20)."""
    with pytest.raises(ConfigError, match=str(seed)):
        train_seeds(from_dict(tiny(backend)), "sac", [seed], [tmp_path / "run"], progress=False)
    assert not (tmp_path / "run").exists()


@pytest.mark.skipif(torch.cuda.is_available(), reason="needs a machine without CUDA")
@pytest.mark.parametrize("backend", ["sb3", "vectorized", "jax"])
def test_a_device_this_machine_lacks_is_refused_before_any_folder(backend, tmp_path):
    cfg = from_dict({**tiny(backend), "train": {**tiny(backend)["train"], "device": "cuda"}})
    with pytest.raises(ConfigError, match="train.device 'cuda' is not on this machine"):
        train_seeds(cfg, "sac", [0], [tmp_path / "run"], progress=False)
    assert not (tmp_path / "run").exists()  # so the corrected config is not refused as "another config"


def test_cli_refuses_a_negative_seed_naming_it(tmp_path):
    res = subprocess.run([sys.executable, "-m", "guardrl.cli", "train", "--method", "sac", "--seed", "-1",
                          "--out", str(tmp_path / "run")], capture_output=True, text=True)
    assert res.returncode == 2 and "-1" in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert not (tmp_path / "run").exists()


def test_a_run_without_checkpoints_says_so(tmp_path, caplog):
    """checkpoint_every == total_steps is valid but writes no checkpoint: the log says what that costs."""
    import logging

    short = from_dict(tiny("vectorized", train={"total_steps": 200, "eval_every": 200, "checkpoint_every": 200},
                           values={"fractions": [1.0]}))
    with caplog.at_level(logging.WARNING, logger="guardrl"):
        train_seeds(short, "sac", [0], [tmp_path / "run"], progress=False)
    assert "no checkpoint is written before the run ends" in caplog.text
    assert latest_checkpoint(tmp_path / "run") is None and snapshot_path(tmp_path / "run", 200).exists()


# -- a backend added through the registry ------------------------------------------------------


class FrozenLearner:
    """A fake backend that never learns: every snapshot is the policy SB3 would start from.

    What the registry asks of a backend, and nothing more: build, load, learn, snapshots, checkpoints.
    """

    def __init__(self, cfg, seeds, t=0):
        from guardrl.backends.common import sb3_initial_states, sb3_policy

        self.cfg, self.seeds, self.t = cfg, list(seeds), t
        self.policies = []
        for state in sb3_initial_states(cfg, self.seeds):
            policy = sb3_policy(cfg)
            policy.load_state_dict(state)
            self.policies.append(policy)

    @classmethod
    def build(cls, cfg, method, seeds):
        return cls(cfg, seeds)

    @classmethod
    def load(cls, cfg, method, seeds, folders):
        import json

        return cls(cfg, seeds, json.loads((Path(folders[0]) / "frozen.json").read_text())["t"])

    @property
    def num_timesteps(self):
        return self.t

    def learn(self, until, bar=None):
        if bar is not None:
            bar.update((until - self.t) * len(self.seeds))
        self.t = until
        return [[] for _ in self.seeds]

    def save_snapshot(self, k, path):
        from guardrl.run_folder import save_policy

        save_policy(self.policies[k], path)

    def save_checkpoint(self, k, folder):
        import json

        (Path(folder) / "frozen.json").write_text(json.dumps({"t": self.t}))


def test_a_backend_added_to_the_registry_trains_and_its_runs_evaluate(tmp_path, monkeypatch):
    """Register a fake backend (this module's FrozenLearner); a config names it, train_seeds drives it
    into ordinary run folders, and evaluation reads them. An unregistered name is refused."""
    from guardrl import backends

    with pytest.raises(ConfigError, match="frozen"):
        from_dict(tiny("frozen"))
    monkeypatch.setitem(backends.BACKENDS, "frozen",
                        backends.BackendSpec("frozen", f"{__name__}:FrozenLearner", max_seeds=None,
                                             planned_steps_per_s=1000))
    cfg = from_dict(tiny("frozen"))
    dirs = train_seeds(cfg, "cbf_filter", [1, 2], [tmp_path / "s1", tmp_path / "s2"], progress=False)
    for d in dirs:
        assert (d / "done.json").exists() and yaml.safe_load((d / "run.yaml").read_text())["train"]["backend"] == "frozen"
    first, last = (weights(snapshot_path(dirs[0], s)) for s in (cfg.snapshot_steps()[0], cfg.snapshot_steps()[-1]))
    assert all(torch.equal(first[k], last[k]) for k in first)  # frozen: it never learnt
    table = evaluate_run(dirs[0], cfg, progress=False)
    assert list(table.columns) == list(COLUMNS) and len(table) == 2 * cfg.evaluation.episodes * len(cfg.snapshot_steps())
