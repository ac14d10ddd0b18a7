"""Runs on the simulated Limo through a real ROS graph, from outside ROS (either ROS).

:class:`NodeSession` starts processes, each in its own process session, logs their output and
kills them all on ``close``; a ROS's session (:class:`guardrl.ros1.runner.RosSession`, a
``roscore`` on a free port; :class:`guardrl.ros2.runner.Ros2Session`, a DDS domain of its own on
this host) adds how its nodes are started. :func:`simulated_runs` drives the whole loop for a
set of starts at once (a simulated Limo and a policy node per start, each pair in its own
namespace, in real time) and returns the recordings' paths. This module imports no ROS: it
runs under guardrl's own environment and starts the nodes under the ROS's own interpreter.
"""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any, Sequence

__all__ = ["NodeSession", "simulated_runs"]

log = logging.getLogger(__name__)


def _signal_group(proc: subprocess.Popen, sig: int) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass


class NodeSession:
    """Processes started against one ROS graph, and stopped together.

    A subclass sets :attr:`package` (the nodes' package, ``guardrl.ros1`` or ``guardrl.ros2``),
    :attr:`bag_suffix` (a recording's name after its run's) and :meth:`node_args` (a node's
    command line from its namespace and parameters), and fills :attr:`env` and :attr:`python`.
    """

    package: str = ""
    bag_suffix: str = ""
    arm_after: float = 4.0
    """Seconds from starting a batch of nodes to arming them (:func:`simulated_runs`): their imports
    (about a core-second each) and, on ROS 2, DDS discovery must be over first, or the first poses
    come late and the runs stop on ``stale_pose``."""

    def __init__(self, folder: str | Path, python: Path, env: dict[str, str]) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.python = python
        self.env = {**env, "PYTHONUNBUFFERED": "1"}
        self.procs: list[subprocess.Popen] = []

    def __enter__(self) -> "NodeSession":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self, name: str, cmd: Sequence[str], **env_vars: str) -> subprocess.Popen:
        """Start ``cmd`` (its output to ``<folder>/<name>.log``) with ``env_vars`` set."""
        env = dict(self.env, **env_vars)
        with open(self.folder / f"{name}.log", "w") as out:
            proc = subprocess.Popen(list(cmd), env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(proc)
        return proc

    def node_args(self, ns: str, params: dict[str, Any]) -> tuple[list[str], dict[str, str]]:
        """A node's arguments and extra environment for namespace ``ns`` and ``params``."""
        raise NotImplementedError

    def node(self, name: str, module: str, ns: str, **params) -> subprocess.Popen:
        """Start a guardrl node (``python -m <package>.<module>``, or a full module path) in ``ns``."""
        module = module if "." in module else f"{self.package}.{module}"
        args, env = self.node_args(ns, params)
        return self.start(name, [str(self.python), "-m", module, *args], **env)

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


def param_text(value: Any) -> str:
    """A parameter's value on a node's command line: strings as they are, the rest as YAML (JSON)."""
    return value if isinstance(value, str) else json.dumps(value)


def simulated_runs(session: NodeSession, policy: str | Path, starts: Sequence[Sequence[float]], cbf: bool,
                   out: str | Path, tag: str = "run", seed: int = 0, timeout: float | None = None,
                   goal: Sequence[float] = (0.5, 0.5), obstacle: Sequence[float] = (0.0, 0.0),
                   batch: int = 5, arm_after: float | None = None) -> list[Path]:
    """One run per start, ``batch`` at a time: a simulated Limo then a policy node per start; the bags.

    Run ``k`` runs in namespace ``/<tag><k>``, its plant noise seeded ``seed + k``, recorded to
    ``<out>/<tag><k>`` (``.bag`` on ROS 1; a bag folder on ROS 2). A batch's policy nodes arm
    together ``arm_after`` seconds (default the session's) after they are started, and the batch
    waits for them to stop (``timeout`` default: the policy's time limit plus 30 s, from arming). Each pair of nodes takes about a tenth of a core (the
    plant at 100 Hz): on two cores five pairs at once keep every pose on time.
    """
    from guardrl.onboard import NumpyActor

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    arm_after = session.arm_after if arm_after is None else arm_after
    env = NumpyActor.load(policy).env
    timeout = env.max_steps * env.dt + 30.0 if timeout is None else timeout
    bags = []
    for first in range(0, len(starts), batch):
        ks = range(first, min(first + batch, len(starts)))
        sims = [session.node(f"sim_{tag}{k}", "sim_limo", f"/{tag}{k}",
                             start=[float(v) for v in starts[k]], seed=seed + k, pose_topic="mocap/pose")
                for k in ks]
        nodes, start_at = [], time.time() + arm_after  # the nodes' imports take a core-second each:
        for k in ks:                                       # all arm together once they are done
            bags.append(out / f"{tag}{k}{session.bag_suffix}")
            nodes.append(session.node(f"policy_{tag}{k}", "policy_node", f"/{tag}{k}",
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
