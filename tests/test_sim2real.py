from __future__ import annotations

import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from guardrl.run_folder import snapshot_path
from guardrl.config_loader import from_dict
from guardrl.front_page import steer_at_obstacle
from guardrl.export import export_numpy_policy, export_policy, load_exported
from guardrl.evaluate import load_policy
from guardrl.sim2real import collision_rate, gap_table, plant_rollout
from guardrl.train import train
from guardrl.trajectories import OUTCOMES, run_trajectories

TINY = {
    "env": {"max_steps": 150},
    "sac": {"net_arch": [16, 16], "learning_starts": 50, "batch_size": 32, "buffer_size": 5000},
    "train": {"total_steps": 500, "eval_every": 100, "checkpoint_every": 500},
    "trajectories": {"starts": 4},
}


@pytest.fixture(scope="module")
def cfg():
    return from_dict(TINY)


@pytest.fixture(scope="module")
def exported(cfg, tmp_path_factory):
    folder = tmp_path_factory.mktemp("deploy")
    run = train(cfg, "cbf_filter", 0, folder / "run", progress=False)
    return run, export_policy(snapshot_path(run, 500), folder / "policy.pt")


@pytest.fixture(scope="module")
def exported_npz(cfg, exported, tmp_path_factory):
    run, _ = exported
    return export_numpy_policy(snapshot_path(run, 500), tmp_path_factory.mktemp("npz") / "policy.npz", cfg.env, cfg.cbf)


def test_export_matches_sb3_predict(exported):
    run, policy_file = exported
    act = load_exported(policy_file)
    policy = load_policy(snapshot_path(run, 500))
    obs = np.random.default_rng(0).uniform(-2, 2, (512, 4)).astype(np.float32)
    np.testing.assert_allclose(act(obs), policy.predict(obs, deterministic=True)[0], atol=1e-6)
    assert np.all(np.abs(act(obs)) <= 0.7 + 1e-6)


def test_exported_file_runs_without_stable_baselines3(exported, tmp_path):
    _, policy_file = exported
    code = (
        "import sys, torch; sys.modules['stable_baselines3'] = None\n"
        f"m = torch.jit.load({str(policy_file)!r})\n"
        "print(m(torch.zeros(3, 4)).shape)\n"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "torch.Size([3, 1])" in res.stdout


@pytest.mark.parametrize("mode", ["without_cbf", "with_cbf"])
def test_trajectory_table_has_sim_and_real_runs(exported, exported_npz, cfg, mode):
    run, _ = exported
    table = run_trajectories(run, cfg, exported_npz, mode=mode)
    assert set(table["plant"]) == {"sim", "real"} and set(table["mode"]) == {mode}
    assert table.groupby("plant")["start"].nunique().to_dict() == {"real": 4, "sim": 4}
    assert set(table["outcome"]) <= set(OUTCOMES)
    sim = table[table["plant"] == "sim"]
    # Simulated runs stop at max steps or at the goal; real ones also when they leave the arena.
    for _, r in sim.groupby("start"):
        assert len(r) == cfg.env.max_steps + 1 or r["outcome"].iloc[0] == "goal"
    real = table[table["plant"] == "real"]
    for _, r in real.groupby("start"):
        inside = (r[["x", "y"]].abs() <= cfg.env.arena_half_size).all(axis=1).to_numpy()
        assert inside[:-1].all()  # only the last pose may lie outside
    if mode == "with_cbf":
        assert (table["outcome"] != "hit").all()
    gap = gap_table(table)
    assert len(gap) == 1 and 0 <= gap["outcome_agreement"].item() <= 1 and gap["mean_distance_m"].item() >= 0


def test_gap_table_by_hand():
    rows = []
    for plant, xs, outcome in (("sim", [0.0, 1.0, 2.0], "hit"), ("real", [0.0, 1.5], "hit")):
        for t, x in enumerate(xs):
            rows.append(dict(method="sac", mode="without_cbf", plant=plant, start=0, t=t, x=x, y=0.0, outcome=outcome))
    gap = gap_table(pd.DataFrame(rows))
    assert gap["outcome_agreement"].item() == 1.0
    assert gap["mean_distance_m"].item() == pytest.approx(0.25)


def test_filter_on_the_plant_keeps_the_steering_policy_out(cfg):
    assert collision_rate(steer_at_obstacle, cfg, cfg.robot, n=40) == 0.0


def test_without_filter_the_plant_does_collide(cfg):
    from guardrl.rollout import Scenes

    run = plant_rollout(steer_at_obstacle, cfg, Scenes.drawn(cfg.env, cfg.cbf, range(20)), "without_cbf",
                        max_steps=300, stop_on_exit=False)
    assert run.ever(run.in_collision).mean() > 0.5
