"""Runs on the simulated Limo through a real ROS 1 master, from outside ROS.

:class:`RosSession` starts a ``roscore`` on a free local port and nodes against it, each in its
own process session, and kills them all on ``close``. :func:`simulated_runs` drives the whole
loop for a set of starts at once (a simulated Limo and a policy node per start, each pair in
its own namespace, in real time) and returns the recordings' paths. This module imports no
ROS: it runs under guardrl's own environment and starts the nodes under ``.venv-ros``.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import time
import xmlrpc.client
from pathlib import Path
from typing import Sequence

__all__ = ["RosSession", "ros_python", "simulated_runs"]

log = logging.getLogger(__name__)


def ros_python() -> Path:
    """The interpreter the nodes run under: ``$GUARDRL_ROS_PYTHON``, else the checkout's ``.venv-ros``."""
    env = os.environ.get("GUARDRL_ROS_PYTHON")
    return Path(env) if env else Path(__file__).resolve().parents[3] / ".venv-ros" / "bin" / "python"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


class RosSession:
    """A ``roscore`` on a free port of 127.0.0.1 and every process started against it."""

    def __init__(self, folder: str | Path, python: str | Path | None = None, timeout: float = 20.0) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.python = Path(python) if python else ros_python()
        if shutil.which("roscore") is None or not self.python.exists():
            raise RuntimeError(f"ROS 1 is not installed here (roscore on PATH, {self.python}): bash scripts/setup-ros.sh")
        port = _free_port()
        self.env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
                    "ROS_HOME": str(self.folder / "ros_home"), "PYTHONUNBUFFERED": "1"}
        self.env.pop("ROS_HOSTNAME", None)
        self.procs: list[subprocess.Popen] = []
        self.start("roscore", ["roscore", "-p", str(port)])
        master = xmlrpc.client.ServerProxy(self.env["ROS_MASTER_URI"])
        deadline = time.monotonic() + timeout
        while True:
            try:
                master.getSystemState("/guardrl")
                break
            except OSError:
                if time.monotonic() > deadline:
                    self.close()
                    raise RuntimeError(f"roscore did not come up in {timeout:g} s: see {self.folder / 'roscore.log'}")
                time.sleep(0.1)

    def __enter__(self) -> "RosSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self, name: str, cmd: Sequence[str], ns: str | None = None, **env_vars: str) -> subprocess.Popen:
        """Start ``cmd`` (its output to ``<folder>/<name>.log``), in namespace ``ns``, with ``env_vars`` set."""
        env = dict(self.env, **({"ROS_NAMESPACE": ns} if ns else {}), **env_vars)
        with open(self.folder / f"{name}.log", "w") as out:
            proc = subprocess.Popen(list(cmd), env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def node(self, name: str, module: str, ns: str, **params) -> subprocess.Popen:
        """Start a guardrl node (``python -m module``) with private parameters ``_key:=value``."""
        args = [f"_{k}:={v if isinstance(v, str) else json.dumps(v)}" for k, v in params.items()]
        return self.start(name, [str(self.python), "-m", module, *args], ns)

    def log(self, name: str) -> str:
        """A started process's output so far."""
        return (self.folder / f"{name}.log").read_text()

    @staticmethod
    def pause(proc: subprocess.Popen) -> None:
        """Freeze a process (SIGSTOP): a node that stops publishing."""
        _signal_group(proc, signal.SIGSTOP)

    def close(self, grace: float = 15.0) -> None:
        """SIGINT every process still running (SIGCONT first), SIGKILL what is left after ``grace``."""
        for proc in reversed(self.procs):
            if proc.poll() is None:
                _signal_group(proc, signal.SIGCONT)
                _signal_group(proc, signal.SIGINT)
        deadline = time.monotonic() + grace
        for proc in self.procs:
            try:
                proc.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _signal_group(proc, signal.SIGKILL)
                proc.wait(5)

    @property
    def running(self) -> list[int]:
        """Pids of the started processes still running."""
        return [p.pid for p in self.procs if p.poll() is None]


def simulated_runs(session: RosSession, policy: str | Path, starts: Sequence[Sequence[float]], cbf: bool,
                   out: str | Path, tag: str = "run", seed: int = 0, timeout: float | None = None,
                   goal: Sequence[float] = (0.5, 0.5), obstacle: Sequence[float] = (0.0, 0.0),
                   batch: int = 5, arm_after: float = 4.0) -> list[Path]:
    """One run per start, ``batch`` at a time: a simulated Limo then a policy node per start; the bags.

    Run ``k`` runs in namespace ``/<tag><k>``, its plant noise seeded ``seed + k``, recorded to
    ``<out>/<tag><k>.bag``. A batch's policy nodes arm together ``arm_after`` seconds after
    they are started, and the batch waits for them to stop (``timeout`` default: the policy's
    time limit plus 30 s, from arming). Each pair of nodes takes about a tenth of a core (the
    plant at 100 Hz): on two cores five pairs at once keep every pose on time.
    """
    from guardrl.onboard import NumpyActor

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    env = NumpyActor.load(policy).env
    timeout = env.max_steps * env.dt + 30.0 if timeout is None else timeout
    bags = []
    for first in range(0, len(starts), batch):
        ks = range(first, min(first + batch, len(starts)))
        sims = [session.node(f"sim_{tag}{k}", "guardrl.ros1.sim_limo", f"/{tag}{k}",
                             start=[float(v) for v in starts[k]], seed=seed + k, pose_topic="mocap/pose")
                for k in ks]
        nodes, start_at = [], time.time() + arm_after  # the nodes' imports take a core-second each:
        for k in ks:                                       # all arm together once they are done
            bags.append(out / f"{tag}{k}.bag")
            nodes.append(session.node(f"policy_{tag}{k}", "guardrl.ros1.policy_node", f"/{tag}{k}",
                                      policy=str(policy), cbf=bool(cbf), pose_topic="mocap/pose", bag=str(bags[-1]),
                                      goal=[float(v) for v in goal], obstacle=[float(v) for v in obstacle],
                                      start_at=start_at))
        deadline = time.monotonic() + arm_after + timeout
        try:
            for k, proc in zip(ks, nodes):
                try:
                    proc.wait(max(1.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    raise RuntimeError(f"policy node {tag}{k} did not stop in {timeout:g} s: "
                                       f"{session.log(f'policy_{tag}{k}')}") from None
                if proc.returncode != 0:
                    raise RuntimeError(f"policy node {tag}{k} failed (exit {proc.returncode}): "
                                       f"{session.log(f'policy_{tag}{k}')}")
        finally:
            for proc in sims:
                _signal_group(proc, signal.SIGINT)
            for proc in sims:
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    _signal_group(proc, signal.SIGKILL)
    log.info("%d runs on the simulated Limo, recordings in %s", len(bags), out)
    return bags
