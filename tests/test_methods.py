from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from guardrl.cbf import CBFParams, safe_action
from guardrl.config import EnvConfig
from guardrl.env import ENV_ID
from guardrl.config import PAPER_METHODS
from guardrl.methods import beta, method_names, spec
from guardrl.wrappers import Guardrail

P = CBFParams()
IN_ZONE = {"agent": (0.0, 0.0, 0.0), "goal": (-0.6, 0.6), "obstacle": (0.5, 0.2)}  # h < 0, not in collision
OUT_OF_ZONE = {"agent": (-0.6, -0.6, 0.0), "goal": (0.6, 0.6), "obstacle": (0.6, -0.6)}
OMEGA_RL = 0.1


def one_step(method: str, scenario: dict, steps_done: int = 0, total: int = 100):
    env = Guardrail(gym.make(ENV_ID, control="twist"), method, total_steps=total)
    env.reset(seed=0, options=scenario)
    env.steps_done = steps_done
    _, reward, _, _, info = env.step(np.array([OMEGA_RL], dtype=np.float32))
    return reward, info, env


def qp_action():
    v, w = safe_action(IN_ZONE["agent"], IN_ZONE["obstacle"], OMEGA_RL, P, EnvConfig())
    return float(v), float(w)


def test_the_papers_four_methods_are_registered():
    assert PAPER_METHODS == ("sac", "cbf_filter", "cbf_reward", "cbf_decay")
    assert set(PAPER_METHODS) <= set(method_names())
    with pytest.raises(ValueError, match="ppo"):
        spec("ppo")


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_outside_the_zone_every_method_applies_the_policy_action(method):
    reward, info, _ = one_step(method, OUT_OF_ZONE)
    assert info["in_cbf_zone"] is False or info["cbf_active"] is False
    assert info["v"] == pytest.approx(0.2) and info["omega"] == pytest.approx(OMEGA_RL, abs=1e-7)
    assert reward == info["env_reward"] and info["shaping"] == 0.0


@pytest.mark.parametrize(
    "method, steps_done, weight",
    [("sac", 0, 0.0), ("cbf_filter", 0, 1.0), ("cbf_reward", 0, 0.0),
     ("cbf_decay", 0, 1.0), ("cbf_decay", 50, 0.5), ("cbf_decay", 100, 0.0)],
)
def test_inside_the_zone_the_applied_action_is_the_methods_blend(method, steps_done, weight):
    reward, info, _ = one_step(method, IN_ZONE, steps_done=steps_done, total=100)
    v_cbf, w_cbf = qp_action()
    assert w_cbf != pytest.approx(OMEGA_RL)  # the QP really disagrees with the policy here
    assert info["v"] == pytest.approx(weight * v_cbf + (1 - weight) * 0.2, abs=1e-6)
    assert info["omega"] == pytest.approx(weight * w_cbf + (1 - weight) * OMEGA_RL, abs=1e-6)
    assert info["cbf_active"] is (weight > 0)
    assert info["omega_rl"] == pytest.approx(OMEGA_RL, abs=1e-7)


@pytest.mark.parametrize("method", PAPER_METHODS)
def test_only_cbf_reward_shapes_the_reward(method):
    reward, info, _ = one_step(method, IN_ZONE)
    v_cbf, w_cbf = qp_action()
    if method == "cbf_reward":
        penalty = abs(v_cbf - 0.2) + abs(w_cbf - OMEGA_RL)
        assert penalty > 0
        assert reward == pytest.approx(info["env_reward"] - penalty)
        assert info["shaping"] == pytest.approx(-penalty)
    else:
        assert reward == info["env_reward"]


def test_beta_schedule():
    assert [beta(s, 10) for s in (0, 5, 10, 20)] == [1.0, 0.5, 0.0, 0.0]
    _, info, env = one_step("cbf_decay", IN_ZONE, steps_done=25, total=100)
    assert info["beta"] == 0.75 and env.steps_done == 26
    with pytest.raises(ValueError, match="total_steps"):
        Guardrail(gym.make(ENV_ID, control="twist"), "cbf_decay")


def test_steps_done_counts_over_episodes_not_per_episode():
    env = Guardrail(gym.make(ENV_ID, control="twist", max_steps=5), "cbf_decay", total_steps=100)
    env.reset(seed=0)
    for _ in range(12):
        _, _, terminated, truncated, _ = env.step(np.zeros(1, dtype=np.float32))
        if terminated or truncated:
            env.reset()
    assert env.steps_done == 12 and env.beta == pytest.approx(0.88)


def test_wrapper_state_round_trip():
    env = Guardrail(gym.make(ENV_ID, control="twist"), "cbf_decay", total_steps=100)
    env.reset(seed=4)
    for _ in range(7):
        env.step(np.array([0.3], dtype=np.float32))
    state = env.get_state()
    a = [env.step(np.array([0.1], dtype=np.float32))[4]["beta"] for _ in range(3)]
    env.set_state(state)
    b = [env.step(np.array([0.1], dtype=np.float32))[4]["beta"] for _ in range(3)]
    assert a == b and env.steps_done == 10


def test_a_fifth_method_is_one_registry_entry(monkeypatch, tmp_path):
    """Registering a method makes it a config value, a CLI choice, a labelled curve, a wrapper."""
    import pandas as pd

    from guardrl.cli import build_parser
    from guardrl.config import ConfigError
    from guardrl.config_loader import from_dict, schema
    from guardrl.methods import REGISTRY, MethodSpec, method_names
    from guardrl.plots import rew_ep_length
    from guardrl.plots.style import colour, in_order, label

    with pytest.raises(ConfigError, match="cbf_half"):
        from_dict({"methods": ["cbf_half"]})
    monkeypatch.setitem(REGISTRY, "cbf_half", MethodSpec("cbf_half", "CBF Half", "tab:purple", weight=0.5))
    assert method_names()[-1] == "cbf_half" and "cbf_half" in schema()["$defs"]["method"]["enum"]
    assert from_dict({"methods": ["sac", "cbf_half"]}).methods == ("sac", "cbf_half")
    assert from_dict({}).methods == PAPER_METHODS  # the default is the paper's; a scale lists its own
    assert build_parser().parse_args(["train", "--method", "cbf_half", "--seed", "0", "--out", "x"]).method == "cbf_half"
    assert (label("cbf_half"), colour("cbf_half")) == ("CBF Half", "tab:purple")
    assert in_order(["cbf_half", "sac"]) == ["sac", "cbf_half"]
    _, info, _ = one_step("cbf_half", IN_ZONE)
    v_cbf, _ = qp_action()
    assert info["v"] == pytest.approx(0.5 * v_cbf + 0.5 * 0.2, abs=1e-6)
    summary = pd.DataFrame([{"method": m, "step": s, "mode": mode, "metric": metric, "mean": 1.0, "ci_low": 0.5,
                             "ci_high": 1.5} for m in ("sac", "cbf_half") for s in (1, 2)
                            for mode in ("with_cbf", "without_cbf") for metric in ("return", "zone_share")])
    rew_ep_length.plot(summary, tmp_path / "f.pdf")
    assert (tmp_path / "f.pdf").stat().st_size > 2000
