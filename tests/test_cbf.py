from __future__ import annotations

import numpy as np
import pytest

from conftest import box_max, random_states
from guardrl.cbf import (
    CBFParams,
    barrier,
    barrier_gradient,
    in_zone,
    shifted_point,
)
from guardrl.cbf import safe_action as _safe_action
from guardrl.config import EnvConfig
from guardrl.methods import guard, spec

P = CBFParams()
#: The QP's box: the env's speed and turn-rate limits.
B = EnvConfig()


def safe_action(pose, obstacle, omega_rl, params=P, box=B, solver="closed_form"):
    """The QP in the default env's box."""
    return _safe_action(pose, obstacle, omega_rl, params, box, solver)


def test_defaults_are_table_one_and_spec():
    assert (P.delta, P.kappa, B.v_des, B.omega_max) == (0.45, 500.0, 0.2, 0.7)
    assert (P.eps, P.gamma, B.v_min) == (0.05, 1.0, 0.0)
    assert P.zone_radius == pytest.approx(0.5)


@pytest.mark.parametrize("field", ["delta", "eps", "gamma", "kappa"])
@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_params_reject_bad_values(field, bad):
    with pytest.raises(ValueError, match=field):
        CBFParams(**{field: bad})


@pytest.mark.parametrize("field", ["omega_max", "v_des", "v_min"])
def test_the_speed_limits_are_the_envs(field):
    """The box the QP keeps to is the env's action box: CBFParams has no limits of its own."""
    assert not hasattr(P, field) and hasattr(B, field)
    with pytest.raises(TypeError):
        CBFParams(**{field: 0.1})


def test_env_rejects_v_min_above_v_des_and_a_bad_turn_rate():
    with pytest.raises(ValueError, match="v_min"):
        EnvConfig(v_min=0.3)
    with pytest.raises(ValueError, match="omega_max"):
        EnvConfig(omega_max=0.0)


def test_the_qp_keeps_to_the_box_it_is_given():
    """Another env's limits move the QP's answer with them (the box is an argument, not a default)."""
    pose, obstacle = np.array([0.0, 0.0, 0.0]), np.array([0.45, 0.0])
    slow = EnvConfig(v_des=0.1, omega_max=0.3)
    v, w = safe_action(pose, obstacle, 2.0, box=slow)
    assert 0.0 <= float(v) <= 0.1 and abs(float(w)) <= 0.3
    v_far, w_far = safe_action(pose, np.array([5.0, 5.0]), 2.0, box=slow)
    assert (float(v_far), float(w_far)) == (0.1, 0.3)


def test_barrier_hand_computed():
    # Robot at the origin facing +x, obstacle 1 m ahead: x' = (0.05, 0), |x' - o| = 0.95.
    assert barrier([0, 0, 0], [1, 0]) == pytest.approx(0.95**2 - 0.5**2)
    # Facing away: x' = (-0.05, 0), |x' - o| = 1.05.
    assert barrier([0, 0, np.pi], [1, 0]) == pytest.approx(1.05**2 - 0.25)
    np.testing.assert_allclose(shifted_point([1.0, 2.0, np.pi / 2]), [1.0, 2.05], atol=1e-12)
    assert bool(in_zone([0, 0, 0], [0.5, 0])) and not bool(in_zone([0, 0, 0], [0.6, 0]))


def test_barrier_gradient_matches_finite_difference():
    rng = np.random.default_rng(1)
    pose = np.c_[rng.uniform(-1, 1, (50, 2)), rng.uniform(-np.pi, np.pi, 50)]
    obstacle = rng.uniform(-1, 1, (50, 2))
    v, w = rng.uniform(0, 0.2, 50), rng.uniform(-0.7, 0.7, 50)
    h, a_v, a_w = barrier_gradient(pose, obstacle)
    dt = 1e-6
    moved = pose + dt * np.c_[v * np.cos(pose[:, 2]), v * np.sin(pose[:, 2]), w]
    numeric = (barrier(moved, obstacle) - h) / dt
    np.testing.assert_allclose(a_v * v + a_w * w, numeric, atol=1e-5)


def test_outside_interaction_the_qp_returns_the_desired_action():
    # Far from the obstacle the constraint is slack: the answer is (v_des, clip(omega_rl)).
    v, w = safe_action([0, 0, 0], [5, 5], 0.3)
    assert (float(v), float(w)) == pytest.approx((0.2, 0.3))
    v, w = safe_action([0, 0, 0], [5, 5], 2.0)
    assert (float(v), float(w)) == pytest.approx((0.2, 0.7))


def test_head_on_the_qp_turns_or_slows():
    # Obstacle straight ahead inside the zone: going straight at v_des violates the constraint.
    pose, obstacle = np.array([0.0, 0.0, 0.0]), np.array([0.5, 0.0])
    h, a_v, a_w = barrier_gradient(pose, obstacle)
    assert a_v * 0.2 + P.gamma * h < 0
    v, w = safe_action(pose, obstacle, 0.0)
    assert float(v) < 0.2 or abs(float(w)) > 0


@pytest.mark.parametrize("n", [300, pytest.param(10_000, marks=pytest.mark.slow)])
def test_solvers_agree_on_many_states(states_10k, n):
    states = {k: v[:: 10_000 // n] for k, v in states_10k.items()}  # every kind of state, in proportion
    v_c, w_c = safe_action(**states, solver="closed_form")
    v_r, w_r = safe_action(**states, solver="cvxpy")
    h, best = box_max(states["pose"], states["obstacle"])
    # The set really mixes the three kinds of state (a third of each).
    assert np.sum(best < 0) > n // 10, "too few infeasible states"
    assert np.sum(np.isclose(h, 0.0, atol=1e-12)) > 3 * n // 10, "too few boundary states"
    assert np.sum((best >= 0) & (h < 0)) > n // 10, "too few feasible states inside the zone"
    np.testing.assert_allclose(v_c, v_r, atol=1e-5)
    np.testing.assert_allclose(w_c, w_r, atol=1e-5)


def test_closed_form_satisfies_constraint_when_feasible_and_least_violation_otherwise():
    s = random_states(100_000, seed=7)
    v, w = safe_action(**s)
    h, a_v, a_w = barrier_gradient(s["pose"], s["obstacle"])
    _, best = box_max(s["pose"], s["obstacle"])
    margin = a_v * v + a_w * w + P.gamma * h
    feasible = best >= 0
    assert np.all(margin[feasible] >= -1e-12)
    # Where nothing in the box is safe, the answer comes as close as any box point can.
    np.testing.assert_allclose(margin[~feasible], best[~feasible], atol=1e-12)


def test_closed_form_is_optimal_against_a_dense_grid():
    s = random_states(300, seed=3)
    v, w = safe_action(**s)
    h, a_v, a_w = barrier_gradient(s["pose"], s["obstacle"])
    _, best = box_max(s["pose"], s["obstacle"])
    gv, gw = np.meshgrid(np.linspace(0, B.v_des, 201), np.linspace(-B.omega_max, B.omega_max, 281))
    gv, gw = gv.ravel(), gw.ravel()
    for i in np.flatnonzero(best >= 0):
        ok = a_v[i] * gv + a_w[i] * gw + P.gamma * h[i] >= 0
        grid_cost = np.min(P.kappa * (gv[ok] - B.v_des) ** 2 + (gw[ok] - s["omega_rl"][i]) ** 2, initial=np.inf)
        cost = P.kappa * (v[i] - B.v_des) ** 2 + (w[i] - s["omega_rl"][i]) ** 2
        assert cost <= grid_cost + 1e-9


@pytest.mark.parametrize("solver", ["closed_form", "cvxpy"])
def test_degenerate_obstacle_on_the_shifted_point(solver):
    # a = 0: the controls cannot change h; ties are broken by the objective.
    pose = np.array([0.0, 0.0, 0.3])
    v, w = safe_action(pose, shifted_point(pose), 0.25, solver=solver)
    assert (float(v), float(w)) == pytest.approx((0.2, 0.25), abs=1e-6)


@pytest.mark.parametrize("shape", [(), (7,), (3, 4)])
def test_batch_shapes_and_bounds(shape):
    n = int(np.prod(shape)) if shape else 1
    s = random_states(max(n, 3), seed=11)
    pose = s["pose"][:n].reshape(*shape, 3)
    obstacle = s["obstacle"][:n].reshape(*shape, 2)
    omega = s["omega_rl"][:n].reshape(shape)
    v, w = safe_action(pose, obstacle, omega)
    assert v.shape == shape and w.shape == shape
    assert np.all((v >= 0) & (v <= 0.2)) and np.all(np.abs(w) <= 0.7)
    assert not np.any(np.isnan(v)) and not np.any(np.isnan(w))


def test_broadcasting_one_pose_many_policy_actions():
    v, w = safe_action([0, 0, 0], [0.45, 0.05], np.linspace(-1, 1, 5))
    assert v.shape == (5,) and w.shape == (5,)


def test_never_nan_or_outside_box_on_extreme_input():
    pose = np.array([[0, 0, 0], [1e3, -1e3, 1e3], [0.0, 0.0, -7.0]])
    obstacle = np.array([[0, 0], [1e3, -1e3], [1e-9, 0]])
    v, w = safe_action(pose, obstacle, np.array([1e6, -1e6, 0.0]))
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(w))
    assert np.all((v >= 0) & (v <= 0.2)) and np.all(np.abs(w) <= 0.7)


def test_bad_input_is_named():
    with pytest.raises(ValueError, match="pose"):
        safe_action([0, 0], [1, 1], 0.0)
    with pytest.raises(ValueError, match="obstacle"):
        safe_action([0, 0, 0], [1, 1, 1], 0.0)
    with pytest.raises(ValueError, match="solver"):
        safe_action([0, 0, 0], [1, 1], 0.0, solver="magic")
    with pytest.raises(ValueError, match="finite"):
        safe_action([0, 0, np.nan], [1, 1], 0.0)


def test_the_filter_passes_through_outside_the_zone():
    """The deployment filter (cbf_filter's guard): the QP's action in the zone, the policy's outside."""
    pose = np.array([[0, 0, 0], [0, 0, 0]])
    obstacle = np.array([[0.45, 0.0], [3.0, 0.0]])
    g = guard(spec("cbf_filter"), pose, obstacle, np.array([0.1, 0.1]), 1.0, P, B)
    v, w, active = g.v, g.omega, g.cbf_active
    assert active.tolist() == [True, False] and g.zone.tolist() == [True, False]
    assert (v[1], w[1]) == (0.2, 0.1)
    v_qp, w_qp = safe_action(pose[0], obstacle[0], 0.1)
    assert (v[0], w[0]) == (float(v_qp), float(w_qp))


@pytest.mark.parametrize("offset", [1e-9, 1e-8, 1e-7])
@pytest.mark.parametrize("omega_rl", [0.3, -0.5])
def test_ill_conditioned_infeasible_states_agree_on_v_and_the_margin(offset, omega_rl):
    """Issue 20, item 7: deep in the zone, the obstacle ``offset`` m off the heading line, the
    omega coefficient a_w is ~0.1 x offset (1e-10 to 1e-8). Nothing in the box is safe; the
    least violation is the vertex v = 0, omega = -omega_max, better than any other omega by only
    |a_w| x (omega_max - omega), below both solvers' tolerances: the closed form takes the vertex
    down to its no-effect floor (the whole omega range moving h_dot by 1e-9 m^2/s), below which
    the objective keeps the policy's omega; the reference may do either. What holds, and what
    docs/internals.md states: the two agree on v and on the margin (the constraint's value) to 1e-8;
    omega may differ by up to 2 omega_max (1e-9: closed form 0.3, reference -0.695)."""
    pose, obstacle = np.array([[0.0, 0.0, 0.0]]), np.array([[0.3, offset]])
    h, a_v, a_w = barrier_gradient(pose, obstacle)
    _, best = box_max(pose, obstacle)
    assert best[0] < 0 and 0 < -a_w[0] < 1e-7  # infeasible, and ill-conditioned
    v_c, w_c = safe_action(pose, obstacle, np.array([omega_rl]), solver="closed_form")
    v_r, w_r = safe_action(pose, obstacle, np.array([omega_rl]), solver="cvxpy")
    # Below _NO_EFFECT (the whole omega range moves h_dot by < 1e-9 m^2/s) omega counts as having
    # no effect and the objective keeps the policy's omega (SPEC: ties broken by the objective).
    no_effect = abs(a_w[0]) * 2 * B.omega_max < 1e-9
    assert (float(v_c[0]), float(w_c[0])) == (0.0, omega_rl if no_effect else -B.omega_max)
    margin = lambda v, w: a_v * v + a_w * w + P.gamma * h  # noqa: E731
    np.testing.assert_allclose(margin(v_c, w_c), best, rtol=0, atol=1e-9)  # the least violation, to _NO_EFFECT
    np.testing.assert_allclose(margin(v_r, w_r), margin(v_c, w_c), rtol=0, atol=1e-8)
    np.testing.assert_allclose(v_r, v_c, atol=1e-5)
