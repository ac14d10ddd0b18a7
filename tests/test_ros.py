"""The robot loop against a real ROS 1 master: roscore, the simulated Limo and the policy node.

Needs ``bash scripts/setup-ros.sh`` (Debian's ROS 1 and ``.venv-ros``); skipped without it.
Every process runs in its own session and is killed at the end; the nodes run under
``.venv-ros``, which has no torch. The ten starts of the trajectory figure run at once, each
pair of nodes in its own namespace, in real time (10 Hz control, 100 Hz motion capture).
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import time
import xmlrpc.client
from pathlib import Path

import numpy as np
import pytest

from guardrl.config import from_dict
from guardrl.onboard import NumpyActor
from guardrl.recordings import read_recording, recordings_table
from guardrl.sim2real import plant_trajectories, start_poses

REPO = Path(__file__).resolve().parents[1]
ROS_PY = REPO / ".venv-ros" / "bin" / "python"
POLICY = REPO / "docs" / "policies" / "laptop_sac_seed0.npz"

pytestmark = [
    pytest.mark.ros,
    pytest.mark.skipif(shutil.which("roscore") is None or not ROS_PY.exists(),
                       reason="ROS 1 is not installed here: bash scripts/setup-ros.sh"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Ros:
    """A roscore on a free port, and every process started against it (killed by ``close``)."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        port = _free_port()
        self.env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
                    "ROS_HOME": str(folder / "ros_home"), "PYTHONUNBUFFERED": "1"}
        self.env.pop("ROS_HOSTNAME", None)
        self.procs: list[subprocess.Popen] = []
        self.start("roscore", ["roscore", "-p", str(port)])
        master = xmlrpc.client.ServerProxy(self.env["ROS_MASTER_URI"])
        for _ in range(200):
            try:
                master.getSystemState("/test")
                return
            except OSError:
                time.sleep(0.1)
        raise RuntimeError(f"roscore did not come up: {(folder / 'roscore.log').read_text()}")

    def start(self, name: str, cmd: list[str], ns: str | None = None) -> subprocess.Popen:
        env = dict(self.env, **({"ROS_NAMESPACE": ns} if ns else {}))
        log = open(self.folder / f"{name}.log", "w")
        proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def node(self, name: str, module: str, ns: str, **params) -> subprocess.Popen:
        args = [f"_{k}:={json.dumps(v) if not isinstance(v, str) else v}" for k, v in params.items()]
        return self.start(name, [str(ROS_PY), "-m", module, *args], ns)

    def close(self) -> None:
        for proc in reversed(self.procs):
            if proc.poll() is None:
                with_group(proc, signal.SIGCONT)
                with_group(proc, signal.SIGINT)
        deadline = time.monotonic() + 15
        for proc in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with_group(proc, signal.SIGKILL)
                proc.wait(5)
        assert all(p.poll() is not None for p in self.procs)


def with_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


@pytest.fixture
def ros(tmp_path):
    r = Ros(tmp_path)
    yield r
    r.close()
    leftover = subprocess.run(["pgrep", "-f", str(tmp_path)], capture_output=True, text=True).stdout.split()
    assert not leftover, f"processes left running: {leftover}"


def run_starts(ros: Ros, starts: np.ndarray, cbf: bool, tag: str, timeout: float = 150.0) -> list:
    """Each start in its own namespace: a simulated Limo, then the policy node; the recordings."""
    nodes = []
    for k, start in enumerate(starts):
        ns = f"/{tag}{k}"
        ros.node(f"sim_{tag}{k}", "guardrl.ros1.sim_limo", ns, start=[float(v) for v in start], seed=k,
                 pose_topic="mocap/pose")
    time.sleep(1.0)
    for k in range(len(starts)):
        nodes.append(ros.node(f"policy_{tag}{k}", "guardrl.ros1.policy_node", f"/{tag}{k}", policy=str(POLICY),
                              cbf=cbf, pose_topic="mocap/pose", bag=str(ros.folder / f"{tag}{k}.bag")))
    deadline = time.monotonic() + timeout
    for k, proc in enumerate(nodes):
        proc.wait(max(1.0, deadline - time.monotonic()))
        assert proc.returncode == 0, (ros.folder / f"policy_{tag}{k}.log").read_text()
    return [read_recording(ros.folder / f"{tag}{k}.bag") for k in range(len(starts))]


@pytest.mark.parametrize("mode", ["with_cbf", "without_cbf"])
def test_the_trajectory_figures_starts_on_the_simulated_limo(ros, mode):
    cfg = from_dict({})
    starts = start_poses(cfg)
    t0 = time.monotonic()
    recs = run_starts(ros, starts, cbf=mode == "with_cbf", tag="r")
    wall = time.monotonic() - t0
    assert all(r.stop_reason in ("goal_reached", "left_arena", "time_limit") for r in recs), [r.stop for r in recs]
    table = recordings_table(recs, cfg.env.collision_distance, cfg.env.goal_distance)
    robot = table.groupby("start")["outcome"].first()
    actor = NumpyActor.load(POLICY)
    plant = plant_trajectories(actor.predict, cfg, mode, seed=0).groupby("start")["outcome"].first()
    agree = int((robot == plant).sum())
    print(f"\n{mode}: ROS outcomes {robot.tolist()}, in-process plant {plant.tolist()}: "
          f"{agree}/10 agree; {wall:.0f} s wall")
    if mode == "with_cbf":
        assert (robot != "hit").all()
    assert agree >= 9
    for r in recs:  # every tick sent a twist, the first poses are the starts
        assert len(r.commands) >= len(r.poses) and np.isfinite(r.commands).all()
    first = np.array([r.poses[0, 1:3] for r in recs])
    np.testing.assert_allclose(first, starts[:, :2], atol=0.05)  # up to a tick of motion


def test_a_paused_limo_stops_the_robot_within_two_periods(ros):
    sim = ros.node("sim", "guardrl.ros1.sim_limo", "/p", start=[-0.5, -0.5, 0.8], pose_topic="mocap/pose")
    time.sleep(1.0)
    node = ros.node("policy", "guardrl.ros1.policy_node", "/p", policy=str(POLICY), pose_topic="mocap/pose",
                    bag=str(ros.folder / "p.bag"))
    time.sleep(3.0)
    assert node.poll() is None, (ros.folder / "policy.log").read_text()
    with_group(sim, signal.SIGSTOP)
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
