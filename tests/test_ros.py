"""The robot loop against a real ROS 1 master: roscore, the simulated Limo and the policy node.

Needs ``bash scripts/setup-ros.sh`` (Debian's ROS 1 and ``.venv-ros``); skipped without it,
and deselected by default (real time: ``pytest -m ros``). The nodes run under ``.venv-ros``,
which has no torch. The ten starts of the trajectory figure run at once, each pair of nodes in
its own namespace (10 Hz control, 100 Hz motion capture); every process is gone at the end.
"""

from __future__ import annotations

import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import ten_starts_on_the_simulated_limo
from guardrl.recordings import read_recording
from guardrl.ros1.runner import RosSession, ros_python

POLICY = Path(__file__).resolve().parents[1] / "docs" / "policies" / "laptop_sac_seed0.npz"

pytestmark = [
    pytest.mark.ros,
    pytest.mark.xdist_group("ros"),  # real time: one worker runs them all, one after another
    pytest.mark.skipif(shutil.which("roscore") is None or not ros_python().exists(),
                       reason="ROS 1 is not installed here: bash scripts/setup-ros.sh"),
]


@pytest.fixture
def ros(tmp_path):
    session = RosSession(tmp_path)
    yield session
    session.close()
    assert session.running == [], "processes left running"


def test_the_ros_python_has_no_torch(ros):
    import subprocess

    res = subprocess.run([str(ros.python), "-c", "import importlib.util as u, rospy, guardrl.onboard; "
                          "print(u.find_spec('torch'), u.find_spec('stable_baselines3'))"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["None", "None"]


@pytest.mark.parametrize("mode", ["with_cbf", "without_cbf"])
def test_the_trajectory_figures_starts_on_the_simulated_limo(ros, tmp_path, mode):
    ten_starts_on_the_simulated_limo(ros, POLICY, mode, tmp_path / "bags", "ROS 1")


def test_a_paused_limo_stops_the_robot_within_two_periods(ros):
    sim = ros.node("sim", "guardrl.ros1.sim_limo", "/p", start=[-0.5, -0.5, 0.8], pose_topic="mocap/pose")
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/p", policy=str(POLICY), pose_topic="mocap/pose",
                    bag=str(ros.folder / "p.bag"))
    time.sleep(3.0)
    assert node.poll() is None, ros.log("policy")
    ros.pause(sim)
    node.wait(10)
    rec = read_recording(ros.folder / "p.bag")
    assert rec.stop_reason == "stale_pose", rec.stop
    late = rec.stop_time - rec.mocap[-1, 0]
    print(f"\nstale-pose stop {late:.3f} s after the last pose (2 periods = 0.2 s)")
    assert 0.2 < late <= 0.2 + 0.06  # the watchdog runs at five times the control rate
    assert (rec.commands[-1, 1:] == 0).all()


def test_a_non_finite_pose_stops_the_robot(ros):
    ros.node("sim", "guardrl.ros1.sim_limo", "/n", start=[-0.5, -0.5, 0.8], pose_topic="mocap/pose", nan_after=2.0)
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/n", policy=str(POLICY), pose_topic="mocap/pose",
                    bag=str(ros.folder / "n.bag"))
    node.wait(20)
    rec = read_recording(ros.folder / "n.bag")
    assert rec.stop_reason == "non_finite", rec.stop
    assert (rec.commands[-1, 1:] == 0).all()


def test_sigterm_stops_the_robot_with_a_zero_twist(ros):
    import signal

    ros.node("sim", "guardrl.ros1.sim_limo", "/s", start=[-0.5, -0.5, 0.8], pose_topic="mocap/pose")
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/s", policy=str(POLICY), pose_topic="mocap/pose",
                    bag=str(ros.folder / "s.bag"))
    time.sleep(3.0)
    node.send_signal(signal.SIGTERM)
    assert node.wait(10) == 0
    rec = read_recording(ros.folder / "s.bag")
    assert rec.stop_reason == "shutdown", rec.stop
    assert (rec.commands[-1, 1:] == 0).all() and (rec.commands[:-1, 1] > 0).any()


def test_the_launch_files_run_the_loop(ros, tmp_path):
    repo = POLICY.parents[2]
    bag = tmp_path / "launch.bag"
    proc = ros.start("roslaunch", ["roslaunch", "guardrl_limo", "sim_limo.launch", f"policy:={POLICY}",
                                   "start:=[-0.45, -0.47, 0.8]", f"bag:={bag}"],
                     ROS_PACKAGE_PATH=str(repo / "ros"), PATH=f"{ros.python.parent}:{ros.env['PATH']}")
    assert proc.wait(90) == 0, ros.log("roslaunch")
    rec = read_recording(bag)
    assert rec.stop_reason in ("goal_reached", "left_arena"), rec.stop
    assert rec.meta["mode"] == "with_cbf" and len(rec.poses) > 10


def test_odometry_poses_in_another_frame_drive_it_alike(ros):
    """The Limo's /odom (nav_msgs/Odometry) in a frame whose origin is not the arena's."""
    origin = [1.0, -2.0, 0.5]  # the arena's origin and heading in the odometry frame
    c, s = np.cos(origin[2]), np.sin(origin[2])
    start = np.array([-0.45, -0.47, 0.8])
    in_odom = [origin[0] + c * start[0] - s * start[1], origin[1] + s * start[0] + c * start[1], start[2] + origin[2]]
    ros.node("sim", "guardrl.ros1.sim_limo", "/o", start=in_odom, pose_topic="odom", pose_type="Odometry")
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/o", policy=str(POLICY), pose_topic="odom",
                    pose_type="Odometry", origin=origin, bag=str(ros.folder / "o.bag"))
    node.wait(60)
    rec = read_recording(ros.folder / "o.bag")
    assert rec.stop_reason in ("goal_reached", "left_arena"), rec.stop
    np.testing.assert_allclose(rec.poses[0, 1:3], start[:2], atol=0.05)  # seen in the arena frame


def test_a_dry_run_logs_twists_and_sends_none(ros):
    ros.node("sim", "guardrl.ros1.sim_limo", "/d", start=[-0.45, -0.47, 0.8], pose_topic="mocap/pose")
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/d", policy=str(POLICY), pose_topic="mocap/pose",
                    dry_run=True, time_limit=3.0, bag=str(ros.folder / "d.bag"))
    assert node.wait(30) == 0, ros.log("policy")
    rec = read_recording(ros.folder / "d.bag")
    assert rec.meta["dry_run"] is True and rec.stop_reason == "time_limit", rec.stop
    assert (rec.commands[:, 1] == 0.2).sum() >= 25  # about 30 ticks at v_des, logged
    np.testing.assert_allclose(rec.mocap[-1, 1:3], rec.mocap[0, 1:3], atol=0.005)  # the robot never moved
