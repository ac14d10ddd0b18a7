from __future__ import annotations

import inspect
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import guardrl
from guardrl.cbf import CBFParams, barrier
from guardrl.dynamics import unicycle_step, wrap_angle
from guardrl.env import ENV_ID, UnicycleObstacleEnv, observe


def make(**kwargs) -> UnicycleObstacleEnv:
    return gym.make(ENV_ID, **kwargs).unwrapped


def test_registered_on_import():
    assert ENV_ID == "guardrl/UnicycleObstacle-v0"
    assert ENV_ID in gym.registry
    env = gym.make(ENV_ID)
    assert isinstance(env.unwrapped, UnicycleObstacleEnv)


@pytest.mark.parametrize("code", [
    "import gymnasium as gym, guardrl; env = gym.make('guardrl/UnicycleObstacle-v0')",  # gymnasium first
    "import guardrl, gymnasium as gym; env = gym.make('guardrl/UnicycleObstacle-v0')",  # guardrl first
    "import gymnasium as gym; env = gym.make('guardrl.env:guardrl/UnicycleObstacle-v0')",  # gymnasium alone
])
def test_the_id_is_made_in_a_fresh_process_whichever_loads_first(code):
    """Issue 46: ``import gymnasium, guardrl; gym.make(id)`` failed with NamespaceNotFound."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", code + "; print(type(env.unwrapped).__name__)"],
                         capture_output=True, text=True, check=True).stdout
    assert out.strip() == "UnicycleObstacleEnv"


def test_importing_guardrl_or_the_claims_loads_no_gymnasium():
    import subprocess
    import sys

    code = "import guardrl.analysis.claims, sys; print('gymnasium' in sys.modules, 'torch' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True).stdout.strip() == "False False"


def test_table_one_defaults():
    defaults = {k: p.default for k, p in inspect.signature(UnicycleObstacleEnv).parameters.items()}
    assert defaults["arena_half_size"] == 0.75  # 1.5 m x 1.5 m
    assert defaults["agent_radius"] == 0.2 and defaults["obstacle_radius"] == 0.2
    assert defaults["goal_radius"] == 0.05 and defaults["dt"] == 0.1
    assert defaults["max_steps"] == 1000
    assert (defaults["goal_reward"], defaults["collision_reward"]) == (10.0, -10.0)
    env = make()
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == pytest.approx(-0.7) and env.action_space.high[0] == pytest.approx(0.7)
    assert env.observation_space.shape == (4,)
    assert env.goal_distance == pytest.approx(0.25) and env.collision_distance == pytest.approx(0.4)


@pytest.mark.parametrize("control", ["omega", "twist"])
def test_check_env_passes_without_warnings(control):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(ENV_ID, control=control, render_mode="rgb_array").unwrapped, skip_render_check=False)


def test_twist_action_space():
    env = make(control="twist")
    np.testing.assert_allclose(env.action_space.low, [0.0, -0.7])
    np.testing.assert_allclose(env.action_space.high, [0.2, 0.7])


@pytest.mark.parametrize(
    "pose, goal, obstacle, expected",
    [
        ((0, 0, 0), (1, 0), (0, 1), (1, 0, 0, 1)),  # facing +x: world = body
        ((0, 0, np.pi / 2), (1, 0), (0, 1), (0, -1, 1, 0)),  # facing +y: +x is to the right
        ((1, 1, np.pi), (0, 1), (1, 2), (1, 0, 0, -1)),  # facing -x: the goal is ahead
        ((0.5, -0.5, np.pi / 4), (1.5, 0.5), (0.5, -0.5), (np.sqrt(2), 0, 0, 0)),
    ],
)
def test_observation_is_in_the_agent_frame(pose, goal, obstacle, expected):
    np.testing.assert_allclose(observe(np.array(pose), np.array(goal), np.array(obstacle)), expected, atol=1e-6)
    env = make()
    obs, _ = env.reset(seed=0, options={"agent": pose, "goal": goal, "obstacle": obstacle})
    np.testing.assert_allclose(obs, expected, atol=1e-6)
    assert obs.dtype == np.float32


def test_unicycle_step_hand_computed():
    np.testing.assert_allclose(unicycle_step([0, 0, 0], 0.2, 0.5, 0.1), [0.02, 0, 0.05])
    np.testing.assert_allclose(unicycle_step([1, 1, np.pi / 2], 0.2, 0.0, 0.1), [1, 1.02, np.pi / 2], atol=1e-12)
    assert wrap_angle(np.pi) == pytest.approx(-np.pi)
    batch = unicycle_step(np.zeros((4, 3)), np.full(4, 0.1), np.linspace(-1, 1, 4), 0.1)
    assert batch.shape == (4, 3)


def test_goal_reward_terminates():
    env = make()
    env.reset(seed=0, options={"agent": (0, 0, 0), "goal": (0.265, 0), "obstacle": (-0.6, -0.6)})
    _, reward, terminated, truncated, info = env.step([0.0])
    assert (reward, terminated, truncated) == (10.0, True, False)
    assert info["goal_reached"] and info["env_reward"] == 10.0


def test_one_step_short_of_the_goal_pays_nothing():
    env = make()
    env.reset(seed=0, options={"agent": (0, 0, 0), "goal": (0.275, 0), "obstacle": (-0.6, -0.6)})
    _, reward, terminated, _, info = env.step([0.0])
    assert (reward, terminated, info["goal_reached"]) == (0.0, False, False)


def test_collision_costs_every_step_without_ending():
    env = make()
    # Pinned in contact with the obstacle, driving along its rim.
    env.reset(seed=0, options={"agent": (0, 0, np.pi / 2), "goal": (0.7, 0.7), "obstacle": (0.3, 0)})
    rewards = []
    for _ in range(5):
        _, reward, terminated, truncated, info = env.step([0.0])
        rewards.append(reward)
        assert not terminated and not truncated
        assert info["in_collision"] and info["in_cbf_zone"]
    assert rewards == [-10.0] * 5


def test_goal_and_collision_on_one_step_add_up():
    env = make()
    env.reset(seed=0, options={"agent": (0, 0, 0), "goal": (0.25, 0), "obstacle": (0.0, 0.39)})
    _, reward, terminated, _, _ = env.step([0.0])
    assert reward == 0.0 and terminated


def test_truncates_at_max_steps_and_leaving_the_arena_ends_nothing():
    env = make()
    env.reset(seed=0, options={"agent": (-0.7, -0.7, np.pi), "goal": (0.7, 0.7), "obstacle": (0.7, -0.7)})
    left = False
    for t in range(1, 1001):
        _, reward, terminated, truncated, info = env.step([0.0])
        left |= info["out_of_arena"]
        assert not terminated
        assert truncated == (t == 1000)
    assert left and reward == 0.0


def test_truncation_follows_max_steps():
    env = make(max_steps=3)
    env.reset(seed=1)
    assert [env.step([0.0])[3] for _ in range(3)] == [False, False, True]


def test_drawn_scenarios_respect_the_rules():
    env = make()
    for seed in range(300):
        _, info = env.reset(seed=seed)
        p, g, o = env.pose[:2], env.goal, env.obstacle
        assert np.all(np.abs(np.r_[p, g, o]) <= 0.75)
        assert np.linalg.norm(p - g) > 0.25
        assert np.linalg.norm(p - o) >= 0.4
        assert np.linalg.norm(g - o) >= 0.25
        assert info["h"] > 0 and not info["in_cbf_zone"]
        assert -np.pi <= env.pose[2] < np.pi


def test_pinning_a_subset_draws_the_rest_around_it():
    env = make()
    for seed in range(50):
        env.reset(seed=seed, options={"obstacle": (0.0, 0.0)})
        np.testing.assert_array_equal(env.obstacle, [0.0, 0.0])
        assert barrier(env.pose, env.obstacle, env.cbf) > 0
    env.reset(seed=3, options={"agent": (0.1, 0.2, 0.3)})
    np.testing.assert_array_equal(env.pose, [0.1, 0.2, 0.3])


def test_bad_reset_options_are_named():
    env = make()
    with pytest.raises(ValueError, match="'start'"):
        env.reset(seed=0, options={"start": (0, 0, 0)})
    with pytest.raises(ValueError, match="'agent'"):
        env.reset(seed=0, options={"agent": (0, 0)})


@pytest.mark.parametrize("kwargs, name", [({"dt": 0}, "dt"), ({"max_steps": 0}, "max_steps"),
                                          ({"control": "v"}, "control"), ({"render_mode": "human"}, "render_mode")])
def test_bad_constructor_arguments_are_named(kwargs, name):
    with pytest.raises(ValueError, match=name):
        UnicycleObstacleEnv(**kwargs)


def rollout(seed: int, n: int = 200) -> np.ndarray:
    env = gym.make(ENV_ID)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for _ in range(n):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        out.append(np.r_[obs, reward])
        if terminated or truncated:
            obs, _ = env.reset()
    return np.concatenate(out)


def test_same_seed_same_rollout():
    np.testing.assert_array_equal(rollout(5), rollout(5))
    assert not np.array_equal(rollout(5), rollout(6))


def test_state_round_trip_continues_identically():
    env = make()
    env.reset(seed=2)
    for _ in range(10):
        env.step([0.3])
    state = env.get_state()
    a = [env.step([-0.2])[0] for _ in range(5)] + [env.reset()[0]]
    env.set_state(state)
    b = [env.step([-0.2])[0] for _ in range(5)] + [env.reset()[0]]
    np.testing.assert_array_equal(np.array(a), np.array(b))


def test_render_draws_the_scene():
    env = make(render_mode="rgb_array")
    env.reset(seed=0, options={"agent": (-0.5, -0.5, 0), "goal": (0.5, 0.5), "obstacle": (0, 0)})
    img = env.render()
    assert img.shape == (400, 400, 3) and img.dtype == np.uint8
    centre = img[200, 200]  # the obstacle sits at the origin: red
    assert centre[0] > 150 and centre[1] < 100
    assert make().render() is None


def test_cbf_params_reach_the_reported_barrier():
    env = make(cbf=CBFParams(delta=0.1))
    _, info = env.reset(seed=0, options={"agent": (0, 0, 0), "obstacle": (0.5, 0)})
    assert info["h"] == pytest.approx(0.45**2 - 0.15**2)
    assert guardrl.CBFParams is CBFParams


@pytest.mark.parametrize("control, action", [("omega", [np.nan]), ("twist", [0.2, np.inf])])
def test_a_non_finite_action_is_refused(control, action):
    from guardrl.config import Config
    from guardrl.env import make_env

    cfg = Config()
    env = make_env(cfg.env, cfg.cbf, control=control).unwrapped
    env.reset(seed=0)
    pose = env.pose.copy()
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array(action, dtype=np.float32))
    np.testing.assert_array_equal(env.pose, pose)  # the state is untouched


def test_guardrail_refuses_a_non_finite_action():
    from guardrl.config import Config
    from guardrl.wrappers import make_training_env

    env = make_training_env(Config(), "cbf_filter")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.array([np.nan], dtype=np.float32))
