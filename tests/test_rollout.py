from __future__ import annotations

import io
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from guardrl import plants
from guardrl.run_folder import load_policy
from guardrl.config import ConfigError
from guardrl.config_loader import from_dict
from guardrl.front_page import steer_at_obstacle
from guardrl.config import EnvConfig
from guardrl.env import ENV_ID
from guardrl.evaluate import COLUMNS, MODES, deterministic_act, evaluate_policies, scenarios
from guardrl.rollout import Scenes, Unicycle, rollout
from guardrl.trajectories import plant_trajectories, sim_trajectories

DATA = Path(__file__).parent / "data" / "eval_laptop"

#: The published laptop run's (jax backend) snapshots kept in tests/data, and their evaluation.
SNAPSHOTS = (("cbf_filter", 12000), ("cbf_filter", 120000), ("cbf_decay", 60000))


def test_evaluation_reproduces_the_published_table(renew_golden):
    """Three snapshots of the published laptop run, evaluated as one batch (every snapshot and both
    modes), give the published evaluation table's rows character for character (the QP sums and the
    returns included): the evaluation's golden bits, on any x86-64-v3 CPU (guardrl.kernels).

    Where a change of arithmetic is intended, ``--renew-golden`` rewrites the rows (test_golden.py's
    docstring); once the published run is re-made, its snapshots and rows replace these."""
    import pandas as pd

    cfg = from_dict({"evaluation": {"episodes": 15}})  # the laptop scale's env, CBF and scenarios
    acts = [deterministic_act(load_policy(DATA / f"{m}_seed0_step{s}.pt")) for m, s in SNAPSHOTS]
    rows = [{"method": m, "seed": 0, "step": s, **row}
            for (m, s), part in zip(SNAPSHOTS, evaluate_policies(acts, cfg, MODES, scenarios(cfg))) for row in part]
    buf = io.StringIO()
    pd.DataFrame(rows, columns=list(COLUMNS)).to_csv(buf, index=False)
    if renew_golden:
        (DATA / "published_rows.csv").write_text(buf.getvalue())
    assert buf.getvalue() == (DATA / "published_rows.csv").read_text()


def test_deterministic_act_is_predict():
    policy = load_policy(DATA / "cbf_filter_seed0_step120000.pt")
    obs = np.random.default_rng(0).normal(0, 0.5, (37, 4)).astype(np.float32)
    np.testing.assert_array_equal(deterministic_act(policy)(obs), policy.predict(obs, deterministic=True)[0])


@pytest.mark.parametrize("mode", MODES)
def test_the_rollout_is_the_gym_envs_loop(mode):
    """Without the CBF: the omega env stepped by hand; with it: the CBF filter wrapper. Same poses, bit for bit."""
    from guardrl.wrappers import CBFFilter

    env_cfg = EnvConfig(max_steps=200)
    scenes = Scenes.drawn(env_cfg, from_dict({}).cbf, range(4))
    run = rollout(Unicycle(env_cfg), steer_at_obstacle, scenes, [mode] * 4, env_cfg, from_dict({}).cbf,
                  groups=range(4))
    for k in range(4):
        env = gym.make(ENV_ID, max_steps=200, control="twist" if mode == "with_cbf" else "omega")
        env = CBFFilter(env) if mode == "with_cbf" else env
        obs, _ = env.reset(seed=k)
        poses, collided, done = [env.unwrapped.pose.copy()], False, False
        while not done:
            obs, _, terminated, truncated, info = env.step(steer_at_obstacle(obs)[None])
            poses.append(env.unwrapped.pose.copy())
            collided |= info["in_collision"]
            done = terminated or truncated
        np.testing.assert_array_equal(run.poses(k), np.array(poses))
        assert bool(run.ever(run.in_collision)[k]) == collided
    if mode == "without_cbf":
        assert run.ever(run.in_collision).any()  # the steering policy does hit it without the filter
        assert not run.cbf_active.any()


def test_each_group_is_queried_on_its_own_live_episodes():
    """Two policies in one batch: each sees only its episodes, and only while they run."""
    env_cfg, cbf = EnvConfig(max_steps=50), from_dict({}).cbf
    scenes = Scenes.drawn(env_cfg, cbf, range(3)).repeat(2)
    seen = {"a": [], "b": []}

    def policy(name, omega):
        def act(obs):
            seen[name].append(len(obs))
            return np.full(len(obs), omega)
        return act

    run = rollout(Unicycle(env_cfg), {"a": policy("a", 0.3), "b": policy("b", -0.3)}, scenes,
                  ["without_cbf"] * 6, env_cfg, cbf, groups=["a"] * 3 + ["b"] * 3)
    assert max(seen["a"]) == 3 and max(seen["b"]) == 3
    assert np.all(run.omega_rl[run.taken[:, 0], 0] == 0.3) and np.all(run.omega_rl[run.taken[:, 3], 3] == -0.3)
    assert len(seen["a"]) == int(run.length[:3].max())  # queried while any of its episodes ran
    with pytest.raises(ValueError, match="no policy"):
        rollout(Unicycle(env_cfg), {"a": policy("a", 0.0)}, scenes, ["without_cbf"] * 6, env_cfg, cbf,
                groups=["a"] * 3 + ["b"] * 3)
    with pytest.raises(ValueError, match="unknown mode"):
        rollout(Unicycle(env_cfg), steer_at_obstacle, scenes, ["filtered"] * 6, env_cfg, cbf)


def test_stop_on_exit_ends_an_episode_that_leaves_the_arena():
    env_cfg, cbf = EnvConfig(), from_dict({}).cbf
    scenes = Scenes.of([(0.7, 0.0, 0.0)], (-0.5, -0.5), (-0.5, 0.5))  # heading straight out
    straight = lambda obs: np.zeros(len(obs))  # noqa: E731
    stopped = rollout(Unicycle(env_cfg), straight, scenes, ["without_cbf"], env_cfg, cbf, stop_on_exit=True)
    kept = rollout(Unicycle(env_cfg), straight, scenes, ["without_cbf"], env_cfg, cbf, max_steps=20)
    assert int(stopped.length[0]) == 3 and stopped.out_of_arena[-1, 0]  # 0.7 + 3 x 0.02 > 0.75
    assert int(kept.length[0]) == 20


@pytest.fixture
def ideal_plant():
    """A fake plant kind, registered for the test: the training unicycle itself."""
    spec = plants.PlantSpec("ideal_unicycle", lambda cfg, seed: Unicycle(cfg.env))
    plants.register_plant(spec)
    yield spec
    del plants.PLANTS[spec.name]


def test_a_plant_added_to_the_registry_runs_the_real_trajectories(ideal_plant):
    """A config names the registered fake plant; the figure's "real" runs then are its own, and, the
    plant being the unicycle, they equal the simulated runs pose for pose."""
    with pytest.raises(ConfigError, match="plant"):
        from_dict({"plant": "no_such_plant"})
    cfg = from_dict({"plant": ideal_plant.name, "trajectories": {"starts": 4}})
    real = plant_trajectories(steer_at_obstacle, cfg, "without_cbf")
    sim = sim_trajectories(steer_at_obstacle, cfg, "without_cbf")
    limo = plant_trajectories(steer_at_obstacle, from_dict({"trajectories": {"starts": 4}}), "without_cbf")
    cols = ["start", "t", "x", "y", "theta", "outcome"]
    # the real runs stop on leaving the arena; up to there the ideal plant is the unicycle
    merged = sim[cols].merge(real[cols], on=["start", "t"], suffixes=("_sim", "_real"))
    assert len(merged) == len(real) > 0
    for c in ("x", "y", "theta"):
        np.testing.assert_array_equal(merged[f"{c}_sim"], merged[f"{c}_real"])
    assert not np.allclose(limo[["x", "y"]].to_numpy()[: len(real)], real[["x", "y"]].to_numpy()[: len(limo)])


@pytest.mark.parametrize("query_ended", [False, True])
def test_query_ended_keeps_asking_every_robot(query_ended):
    """With ``query_ended`` (the plant runs) the policy sees the whole group every step, ended
    episodes included, as the published sim2real runs were made; without it, only the live ones."""
    env_cfg, cbf = EnvConfig(), from_dict({}).cbf
    # one start on the goal's doorstep (ends at once), one far from it
    scenes = Scenes.of([(0.3, 0.3, np.pi / 4), (-0.6, -0.6, 0.0)], (0.5, 0.5), (-0.5, 0.5))
    sizes = []

    def act(obs):
        sizes.append(len(obs))
        return np.zeros(len(obs))

    run = rollout(Unicycle(env_cfg), act, scenes, ["without_cbf"] * 2, env_cfg, cbf, max_steps=30,
                  query_ended=query_ended)
    assert int(run.length[0]) < int(run.length[1]) == 30
    assert sizes == ([2] * 30 if query_ended else [2] * int(run.length[0]) + [1] * (30 - int(run.length[0])))


def test_every_variant_of_a_cbf_sweep_is_scored_on_the_same_starts():
    """The ablation's eps moves the CBF's zone, and a drawn start must lie outside the zone: the
    evaluation's scenarios are drawn with the default constants, so eps = 0.2 is scored on the
    starts eps = 0.05 is (issue 41: 2 of the 15 differed), while its training resets keep its own."""
    from guardrl.cbf import CBFParams, barrier
    from guardrl.evaluate import scenarios

    base = from_dict({"evaluation": {"episodes": 15}})
    wide = from_dict({"evaluation": {"episodes": 15}, "cbf": {"eps": 0.2}})
    a, b = scenarios(base), scenarios(wide)
    assert np.array_equal(a.starts, b.starts) and np.array_equal(a.goals, b.goals)
    assert np.array_equal(a.obstacles, b.obstacles)
    # with the variant's own constants two of those starts would have been drawn again (inside its zone)
    inside = barrier(b.starts, b.obstacles, wide.cbf) <= 0
    assert 0 < inside.sum() < len(b) and not (barrier(a.starts, a.obstacles, CBFParams()) <= 0).any()
