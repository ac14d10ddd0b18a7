"""The robot's side without ROS: the NumPy policy and the controller core (guardrl.onboard)."""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from gymnasium import spaces
from stable_baselines3.sac.policies import SACPolicy

from guardrl.cbf import CBFParams
from guardrl.methods import guard, spec
from guardrl.run_folder import load_policy, save_policy
from guardrl.config_loader import from_dict
from guardrl.export import export_numpy_policy
from guardrl.config import EnvConfig
from guardrl.env import observe
from guardrl.onboard import STOP_REASONS, Controller, Limits, NumpyActor
from guardrl.robots.skid_steer import SkidSteerParams
from guardrl.trajectories import plant_trajectories

ENV, CBF = EnvConfig(), CBFParams()


@pytest.fixture(scope="module", params=[[16, 16], [64, 64]], ids=lambda a: "x".join(map(str, a)))
def snapshot(request, tmp_path_factory):
    torch.manual_seed(sum(request.param))
    w = ENV.omega_max
    policy = SACPolicy(spaces.Box(-5, 5, (4,), np.float32), spaces.Box(-w, w, (1,), np.float32),
                       lr_schedule=lambda _: 0.0, net_arch=request.param)
    with torch.no_grad():  # weights large enough that tanh saturates somewhere
        for p in policy.actor.parameters():
            p.mul_(3.0)
    path = tmp_path_factory.mktemp("onboard") / "step.pt"
    save_policy(policy, path)
    return path


@pytest.fixture(scope="module")
def actor(snapshot):
    return NumpyActor.load(export_numpy_policy(snapshot, snapshot.with_suffix(".npz"), ENV, CBF, method="sac", seed=0))


def test_numpy_policy_equals_sb3_predict(snapshot, actor):
    obs = np.random.default_rng(0).uniform(-2, 2, (2048, 4)).astype(np.float32)
    want = load_policy(snapshot).predict(obs, deterministic=True)[0]
    got = actor.predict(obs)
    assert got.dtype == np.float32 and got.shape == (2048, 1)
    np.testing.assert_allclose(got, want, atol=2e-6, rtol=0)
    assert np.abs(got).max() > 0.6  # saturating outputs are covered, not just the middle


def test_numpy_policy_carries_its_training_parameters(actor, snapshot):
    assert actor.env == ENV and actor.cbf == CBF
    assert actor.meta["method"] == "sac" and len(actor.meta["snapshot_sha256"]) == 64


def test_numpy_policy_runs_without_torch_or_sb3(actor, snapshot):
    code = ("import sys; sys.modules['torch'] = None; sys.modules['stable_baselines3'] = None\n"
            "import numpy as np; from guardrl.onboard import NumpyActor\n"
            f"print(NumpyActor.load({str(snapshot.with_suffix('.npz'))!r}).predict(np.zeros((3, 4))).shape)\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert "(3, 1)" in res.stdout


@pytest.mark.parametrize("bad", ["garbage", "wrong_format"])
def test_a_file_that_is_not_a_numpy_policy_is_refused(tmp_path, bad):
    path = tmp_path / "p.npz"
    if bad == "garbage":
        path.write_bytes(b"not a zip")
    else:
        np.savez(path, meta=np.array('{"format": "other"}'))
    with pytest.raises(ValueError, match="not a guardrl NumPy policy"):
        NumpyActor.load(path)


def _rewrite(src: Path, dst: Path, meta=None, drop=(), **arrays) -> Path:
    """A copy of the policy file ``src`` with its meta, some arrays dropped or replaced."""
    with np.load(src, allow_pickle=False) as data:
        out = {k: data[k] for k in data.files if k not in drop}
    if meta is not None:
        out["meta"] = np.array(json.dumps(meta))
    out.update(arrays)
    np.savez(dst, **out)
    return dst


@pytest.mark.parametrize("case, said", [
    ("fewer_layers_in_meta", "meta says 2 layers"), ("inconsistent_shapes", "layer 1"),
    ("wrong_action_bounds", "action bounds"), ("truncated", "not a guardrl NumPy policy"),
    ("empty", "not a guardrl NumPy policy"), ("meta_a_list", "not a mapping"), ("nan_weight", "not finite"),
])
def test_a_policy_file_that_does_not_fit_is_refused_at_load(actor, snapshot, tmp_path, case, said):
    """Issue 33: the published file with meta.layers = 2 loaded and drove on hidden unit 0; shapes
    that do not chain failed at the first tick; truncated or empty files and a list as meta raised
    raw errors. The whole file is checked against the observation and action it must map, at load,
    with one line naming the file."""
    src = snapshot.with_suffix(".npz")
    path = tmp_path / "p.npz"
    with np.load(src, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        w1 = data["w1"]
    if case == "fewer_layers_in_meta":
        _rewrite(src, path, meta={**meta, "layers": 2})
    elif case == "inconsistent_shapes":
        _rewrite(src, path, w1=w1[:, :-1])
    elif case == "wrong_action_bounds":
        _rewrite(src, path, low=np.zeros(2, np.float32), high=np.ones(2, np.float32))
    elif case == "truncated":
        path.write_bytes(src.read_bytes()[: len(src.read_bytes()) // 2])
    elif case == "empty":
        path.write_bytes(b"")
    elif case == "meta_a_list":
        _rewrite(src, path, meta=[1, 2])
    else:
        _rewrite(src, path, w1=np.where(np.arange(w1.size).reshape(w1.shape) == 0, np.nan, w1).astype(np.float32))
    with pytest.raises(ValueError, match=said) as err:
        NumpyActor.load(path)
    assert str(path) in str(err.value) and "\n" not in str(err.value)


def _controller(actor, use_cbf=True, **kw):
    return Controller(actor, goal=(0.5, 0.5), obstacle=(0.0, 0.0), use_cbf=use_cbf, **kw)


@pytest.mark.parametrize("use_cbf", [False, True])
def test_the_command_is_the_envs_observation_policy_and_filter(actor, use_cbf):
    rng = np.random.default_rng(1)
    for k in range(50):  # poses near the obstacle, in and out of the CBF zone
        r, a = rng.uniform(0.42, 0.7), rng.uniform(-np.pi, np.pi)
        pose = np.array([r * np.cos(a), r * np.sin(a), rng.uniform(-np.pi, np.pi)])
        if np.hypot(pose[0] - 0.5, pose[1] - 0.5) <= ENV.goal_distance:
            continue
        cmd = _controller(actor, use_cbf).command(pose, stamp=k * ENV.dt, now=k * ENV.dt)
        assert cmd.stop is None, cmd
        omega_rl = np.clip(actor.predict(observe(pose[None], np.array([[0.5, 0.5]]), np.zeros((1, 2))))[:, 0],
                           -ENV.omega_max, ENV.omega_max)
        if use_cbf:
            g = guard(spec("cbf_filter"), pose[None], np.zeros((1, 2)), omega_rl, 1.0, CBF, ENV)
            assert (cmd.v, cmd.omega, cmd.cbf_active) == (float(g.v[0]), float(g.omega[0]), bool(g.zone[0]))
        else:
            assert (cmd.v, cmd.omega, cmd.cbf_active) == (ENV.v_des, float(omega_rl[0]), False)


@pytest.mark.parametrize("before, pose, reason", [
    ([0.3, 0.0, 0.0], [np.nan, 0.0, 0.0], "non_finite"),
    ([0.3, 0.0, 0.0], [0.3, np.inf, 0.0], "non_finite"),
    ([0.74, 0.0, 0.0], [0.76, 0.0, 0.0], "left_arena"),
    ([0.5, 0.24, 0.0], [0.5, 0.26, 0.0], "goal_reached"),
], ids=["nan", "inf", "outside", "goal"])
def test_each_pose_stop_latches_a_zero_twist_with_its_reason(actor, before, pose, reason):
    ctl = _controller(actor)
    assert ctl.command(before, 0.0, 0.0).stop is None
    cmd = ctl.command(pose, 0.1, 0.1)
    assert (cmd.v, cmd.omega, cmd.stop) == (0.0, 0.0, reason) and reason in STOP_REASONS
    later = ctl.command([-0.5, -0.5, 0.0], 0.2, 0.2)  # a good pose does not restart a stopped robot
    assert (later.v, later.omega, later.stop) == (0.0, 0.0, reason)


def test_a_stale_pose_stops_within_two_periods(actor):
    ctl = _controller(actor)
    assert ctl.command([-0.5, -0.5, 0.0], 1.0, 1.0).stop is None
    assert ctl.watchdog(1.0 + 2 * ENV.dt - 1e-3) is None
    assert ctl.watchdog(1.0 + 2 * ENV.dt + 1e-3).stop == "stale_pose"
    assert "old" in ctl.stopped.detail


@pytest.mark.parametrize("now, detail", [(6.0, "no pose received"), (None, "in the future")])
def test_no_pose_and_a_pose_from_the_future_stop(actor, now, detail):
    ctl = _controller(actor, first_pose_timeout=5.0)
    if now is not None:
        assert ctl.watchdog(0.0) is None and ctl.watchdog(4.9) is None
        assert ctl.watchdog(now).stop == "stale_pose"
    else:
        assert ctl.command([-0.5, -0.5, 0.0], 10.0, 9.0).stop == "stale_pose"
    assert detail in ctl.stopped.detail


def test_a_measured_speed_above_the_limits_stops(actor):
    ctl = _controller(actor, limits=Limits.of_robot(SkidSteerParams()))
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.0).stop is None
    assert ctl.command([-0.48, -0.5, 0.0], 0.1, 0.1).stop is None  # 0.2 m/s
    cmd = ctl.command([-0.30, -0.5, 0.0], 0.2, 0.2)  # 1.8 m/s > 1.5
    assert cmd.stop == "overspeed" and "m/s" in cmd.detail


@pytest.mark.parametrize("second_stamp", [0.1, 0.09, 0.2])
@pytest.mark.parametrize("jump", ["position", "yaw"])
def test_a_motion_capture_jump_stops_whatever_its_stamp_says(actor, second_stamp, jump):
    """Issue 33: x -0.5, -0.49, then +0.1 (a 0.6 m jump), or a yaw flip of pi, stamped 0.1 again or
    0.09 drove on; the jump is now bounded by the robot's limits over the node clock's time since
    the last accepted pose, whatever the stamps say."""
    ctl = _controller(actor, limits=Limits.of_robot(SkidSteerParams()))
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.0).stop is None
    assert ctl.command([-0.49, -0.5, 0.0], 0.1, 0.1).stop is None
    jumped = [0.1, -0.5, 0.0] if jump == "position" else [-0.49, -0.5, np.pi]
    cmd = ctl.command(jumped, second_stamp, 0.2)
    assert cmd.stop == "overspeed", cmd


def test_a_pose_stamp_that_goes_back_stops(actor):
    """Issue 45, case 8: a stamp 0.05 s backwards drove on, and the recording it made was refused whole."""
    ctl = _controller(actor, limits=Limits.of_robot(SkidSteerParams()))
    assert ctl.command([-0.5, -0.5, 0.0], 1.0, 1.0).stop is None
    assert ctl.command([-0.49, -0.5, 0.0], 1.1, 1.1).stop is None
    cmd = ctl.command([-0.48, -0.5, 0.0], 1.05, 1.2)
    assert cmd.stop == "stale_pose" and "went back 0.050 s" in cmd.detail


def test_a_repeated_pose_and_jitter_do_not_stop(actor):
    ctl = _controller(actor, limits=Limits.of_robot(SkidSteerParams()))
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.0).stop is None
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.1).stop is None  # the same pose re-delivered
    assert ctl.command([-0.497, -0.501, 0.01], 0.0, 0.2).stop is None  # mm jitter on a repeated stamp
    assert ctl.command([-0.48, -0.5, 0.01], 0.3, 0.3).stop is None  # driving on


def test_a_commanded_speed_above_the_wheels_stops(actor):
    ctl = _controller(actor, limits=replace(Limits.limo(), max_wheel_speed=0.1))  # v_des = 0.2 is already too fast
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.0).stop == "overspeed"


def test_time_limit_and_shutdown(actor):
    ctl = _controller(actor, time_limit=1.0)
    assert ctl.command([-0.5, -0.5, 0.0], 0.0, 0.0).stop is None
    assert ctl.command([-0.5, -0.5, 0.0], 1.05, 1.05).stop == "time_limit"
    assert ctl.shutdown().stop == "time_limit"  # the first reason stays
    fresh = _controller(actor)
    assert fresh.shutdown().stop == "shutdown"


@pytest.mark.parametrize("mode", ["without_cbf", "with_cbf"])
def test_controller_in_lockstep_with_the_plant_is_sim2reals_real_run(actor, mode):
    """The controller core, stepped with the plant, makes ``sim2real``'s real runs pose for pose."""
    from guardrl.robots.skid_steer import SkidSteerPlant
    from guardrl.trajectories import start_poses

    cfg = from_dict({"trajectories": {"starts": 4}})
    want = plant_trajectories(actor.predict, cfg, mode, seed=3)
    starts, robot = start_poses(cfg), cfg.robot
    plant = SkidSteerPlant(robot, seed=3)
    seen = plant.reset(starts)
    ctls = [Controller(actor, cfg.values.goal, cfg.values.obstacle, mode == "with_cbf", cfg.env, cfg.cbf,
                       Limits.of_robot(robot)) for _ in starts]
    poses = [[p.copy()] for p in plant.pose]
    for step in range(cfg.env.max_steps):
        t = step * robot.control_dt
        cmds = [c.command(seen[i], t, t) for i, c in enumerate(ctls)]
        if all(c.stop for c in cmds):
            break
        seen = plant.step([c.v for c in cmds], [c.omega for c in cmds])
        for i, c in enumerate(cmds):
            if c.stop is None:
                poses[i].append(plant.pose[i].copy())
    assert {c.stopped.stop for c in ctls} <= {"goal_reached", "left_arena"}
    for k in range(len(starts)):
        got, ref = np.array(poses[k]), want[want["start"] == k][["x", "y", "theta"]].to_numpy()
        # the controller stops on the pose it sees (motion capture's, 0.5 mm of noise), sim2real
        # on the true one: a run may end one period apart
        assert abs(len(got) - len(ref)) <= 1, (k, len(got), len(ref))
        m = min(len(got), len(ref))
        np.testing.assert_allclose(got[:m], ref[:m], atol=1e-6)  # float32 matmuls of 1 and 4 rows round apart


@pytest.mark.parametrize("yaw", [-3.0, -0.4, 0.0, 1.2, 3.1])
def test_frames_round_trip(yaw):
    from guardrl.frames import quaternion_yaw, to_arena, yaw_quaternion

    assert quaternion_yaw(*yaw_quaternion(yaw)) == pytest.approx(yaw, abs=1e-12)
    origin = (1.0, -2.0, 0.5)
    c, s = np.cos(origin[2]), np.sin(origin[2])
    x, y = 0.3, -0.2  # a point of the arena, written in the outer frame, comes back
    outer = (origin[0] + c * x - s * y, origin[1] + s * x + c * y, yaw + origin[2])
    assert to_arena(*outer, origin) == pytest.approx((x, y, (yaw + np.pi) % (2 * np.pi) - np.pi), abs=1e-12)
