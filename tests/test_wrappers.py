from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from guardrl.cbf import CBFParams, safe_action
from guardrl.front_page import steer_at_obstacle
from guardrl.config import EnvConfig
from guardrl.env import ENV_ID
from guardrl.rollout import Scenes, Unicycle, rollout
from guardrl.wrappers import CBFFilter


def filtered_env(**kwargs) -> CBFFilter:
    return CBFFilter(gym.make(ENV_ID, control="twist", **kwargs))


def test_needs_a_twist_env():
    with pytest.raises(ValueError, match="control='twist'"):
        CBFFilter(gym.make(ENV_ID))


def test_agent_sees_the_omega_action_space():
    env = filtered_env()
    assert env.action_space.shape == (1,)
    assert env.observation_space == gym.make(ENV_ID).observation_space


def test_outside_the_zone_the_policy_action_is_applied():
    env = filtered_env()
    env.reset(seed=0, options={"agent": (-0.6, -0.6, 0.0), "goal": (0.6, 0.6), "obstacle": (0.6, -0.6)})
    _, _, _, _, info = env.step([0.3])
    assert info["cbf_active"] is False
    assert info["omega_rl"] == pytest.approx(0.3)
    assert info["omega"] == pytest.approx(0.3) and info["v"] == pytest.approx(0.2)


def test_inside_the_zone_the_qp_action_is_applied():
    env = filtered_env()
    # Heading straight at the obstacle, already inside the zone (pinned, so allowed).
    start = (0.0, 0.0, 0.0)
    env.reset(seed=0, options={"agent": start, "goal": (-0.6, 0.6), "obstacle": (0.5, 0.0)})
    _, _, _, _, info = env.step([0.0])
    v, w = safe_action(start, (0.5, 0.0), 0.0, env.unwrapped.cbf, env.unwrapped.params)
    assert info["cbf_active"] is True and info["omega_rl"] == 0.0
    assert info["v"] == pytest.approx(float(v), abs=1e-6) and info["omega"] == pytest.approx(float(w), abs=1e-6)
    assert (info["v"], info["omega"]) != (0.2, 0.0)


def filtered_rollout(seeds, policy: str, steps: int = 1000):
    """The filter's closed loop for many episodes at once (:func:`guardrl.rollout.rollout`), from the
    env's own resets. Returns (collided, reached, the rollout)."""
    env, cbf = EnvConfig(), CBFParams()
    rng = np.random.default_rng(0)
    act = (lambda obs: rng.uniform(-0.7, 0.7, len(obs))) if policy == "random" else steer_at_obstacle
    scenes = Scenes.drawn(env, cbf, seeds)
    run = rollout(Unicycle(env), act, scenes, ["with_cbf"] * len(scenes), env, cbf, max_steps=steps)
    return run.ever(run.in_collision), run.ever(run.goal_reached), run


def test_the_rollout_is_the_wrapper_step_for_step():
    """The batched rollout and the gym wrapper's own loop give the same poses, bit for bit."""
    _, _, run = filtered_rollout(range(3), "steer", steps=300)
    for i in range(3):
        env = filtered_env()
        obs, _ = env.reset(seed=i)
        poses = [env.unwrapped.pose.copy()]
        for _ in range(300):
            obs, _, terminated, truncated, _ = env.step(steer_at_obstacle(obs)[None])
            poses.append(env.unwrapped.pose.copy())
            if terminated:
                break
        np.testing.assert_array_equal(run.poses(i), np.array(poses))


@pytest.mark.parametrize("policy", ["random", "steer"])
def test_filter_never_collides_in_1000_episodes(policy):
    collided, reached, _ = filtered_rollout(range(1000), policy)
    assert not collided.any(), f"{collided.sum()} of 1000 {policy} episodes collided"
    if policy == "random":
        assert reached.sum() > 0  # the episodes are real: some random walks find the goal


def test_without_filter_the_steering_policy_does_collide():
    collided = 0
    for seed in range(20):
        env = gym.make(ENV_ID)
        obs, _ = env.reset(seed=seed)
        for _ in range(200):
            obs, _, _, _, info = env.step(steer_at_obstacle(obs)[None])
            collided += info["in_collision"]
    assert collided > 0


def test_full_wrapper_episodes_never_collide():
    for seed in range(10):
        env = filtered_env()
        env.action_space.seed(seed)
        obs, _ = env.reset(seed=seed)
        done = False
        while not done:
            action = env.action_space.sample() if seed % 2 else steer_at_obstacle(obs)[None]
            obs, _, terminated, truncated, info = env.step(action)
            assert not info["in_collision"]
            done = terminated or truncated
