from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from guardrl.dynamics import unicycle_step
from guardrl.robots.skid_steer import PARAMETER_SOURCES, SkidSteerParams, SkidSteerPlant

LIMO = SkidSteerParams()
COMMANDS = np.random.default_rng(0).uniform([0.0, -0.7], [0.2, 0.7], (80, 2))


def drive(params: SkidSteerParams, commands: np.ndarray, start=(0.1, -0.2, 0.3), seed: int = 0):
    plant = SkidSteerPlant(params, seed=seed)
    plant.reset([start])
    poses, seen = [plant.pose[0].copy()], []
    for v, w in commands:
        seen.append(plant.step(v, w)[0])
        poses.append(plant.pose[0].copy())
    return np.array(poses), np.array(seen)


def test_every_parameter_has_a_source():
    assert set(PARAMETER_SOURCES) == set(SkidSteerParams.__dataclass_fields__)
    assert LIMO.track == 0.176 and LIMO.max_wheel_speed == 1.5 and LIMO.substeps == 100


def test_without_effects_at_the_control_rate_it_is_the_training_unicycle_exactly():
    ideal = replace(LIMO.ideal(), internal_dt=LIMO.control_dt)
    poses, seen = drive(ideal, COMMANDS)
    expected = [np.array([0.1, -0.2, 0.3])]
    for v, w in COMMANDS:
        expected.append(unicycle_step(expected[-1], v, w, 0.1))
    np.testing.assert_allclose(poses, np.array(expected), atol=1e-12)
    np.testing.assert_array_equal(seen, poses[1:])  # no noise: it sees the true pose


def test_without_effects_at_1khz_it_is_the_continuous_unicycle():
    poses, _ = drive(LIMO.ideal(), np.tile([0.2, 0.5], (20, 1)), start=(0, 0, 0))
    # Constant (v, omega): an exact circle of radius v / omega.
    t = 2.0
    th = 0.5 * t
    exact = np.array([0.4 * np.sin(th), 0.4 * (1 - np.cos(th)), th])
    np.testing.assert_allclose(poses[-1], exact, atol=2e-4)


def test_slip_makes_yaw_slower_than_commanded():
    poses, _ = drive(replace(LIMO.ideal(), icr_expansion=1.5), np.tile([0.1, 0.6], (10, 1)), start=(0, 0, 0))
    assert poses[-1, 2] == pytest.approx(0.6 * 1.0 / 1.5, rel=1e-9)


def test_icr_offset_drifts_sideways_only_when_turning():
    straight, _ = drive(replace(LIMO.ideal(), icr_x=0.05), np.tile([0.2, 0.0], (10, 1)), start=(0, 0, 0))
    assert abs(straight[-1, 1]) < 1e-12
    turning, _ = drive(replace(LIMO.ideal(), icr_x=0.05), np.tile([0.0, 0.5], (10, 1)), start=(0, 0, 0))
    assert np.hypot(*turning[-1, :2]) > 1e-3  # turning on the spot, the centre moves


def test_motor_lag_is_first_order_on_a_step():
    params = replace(LIMO.ideal(), motor_tau=0.05)
    plant = SkidSteerPlant(params)
    plant.reset([[0, 0, 0]])
    plant.step(0.2, 0.0)
    # After one period (0.1 s = 2 tau) the wheels reach 1 - e^-2 of the command.
    np.testing.assert_allclose(plant.wheels[0], 0.2 * (1 - np.exp(-2.0)), rtol=1e-9)
    # Distance covered: the integral of the lagged speed (up to the 1 kHz discretisation).
    expected = 0.2 * (0.1 - 0.05 * (1 - np.exp(-2.0)))
    assert plant.pose[0, 0] == pytest.approx(expected, rel=2e-2)


def test_wheel_speeds_saturate():
    plant = SkidSteerPlant(replace(LIMO.ideal(), max_wheel_speed=0.15))
    plant.reset([[0, 0, 0]])
    np.testing.assert_allclose(plant.wheel_commands(0.2, 0.7), [[0.2 - 0.7 * 0.088, 0.15]])
    plant.step(0.2, 0.7)
    assert plant.wheels.max() <= 0.15 + 1e-12


@pytest.mark.parametrize("latency", [1, 2])
def test_latency_delays_the_command_by_whole_periods(latency):
    plant = SkidSteerPlant(replace(LIMO.ideal(), latency_steps=latency))
    plant.reset([[0, 0, 0]])
    for _ in range(latency):
        plant.step(0.2, 0.0)
        assert plant.pose[0, 0] == 0.0
    plant.step(0.2, 0.0)
    assert plant.pose[0, 0] == pytest.approx(0.02)


def test_noise_reaches_the_observation_never_the_true_pose():
    commands = np.tile([0.2, 0.3], (30, 1))
    noisy_true, noisy_seen = drive(LIMO.without("latency").without("lag").without("slip"), commands, seed=1)
    clean_true, _ = drive(LIMO.ideal(), commands)
    np.testing.assert_array_equal(noisy_true, clean_true)  # open loop: noise cannot move the robot
    err = noisy_seen - noisy_true[1:]
    assert 0 < np.std(err[:, :2]) < 3 * LIMO.pose_noise_xy
    assert 0 < np.std(err[:, 2]) < 3 * LIMO.pose_noise_theta


def test_same_seed_same_noise():
    a = drive(LIMO, COMMANDS, seed=3)[1]
    b = drive(LIMO, COMMANDS, seed=3)[1]
    np.testing.assert_array_equal(a, b)
    other = drive(LIMO, COMMANDS, seed=4)[1]
    assert not np.array_equal(a, other)  # the noise is the seed's, not fixed


@pytest.mark.parametrize("field, bad", [("icr_expansion", 0.5), ("motor_tau", -1.0), ("latency_steps", 1.5),
                                        ("internal_dt", 0.03), ("track", 0.0)])
def test_bad_parameters_are_named(field, bad):
    with pytest.raises(ValueError, match=field if field != "internal_dt" else "multiple"):
        SkidSteerParams(**{field: bad})
