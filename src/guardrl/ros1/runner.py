"""The ROS 1 session: a ``roscore`` on a free local port of 127.0.0.1, and the nodes started against it.

This module imports no ROS: it runs under guardrl's own environment and starts the nodes
under ``.venv-ros``. :func:`guardrl.node_runner.simulated_runs` drives the loop on it.
"""

from __future__ import annotations

import os
import shutil
import socket
import time
import xmlrpc.client
from pathlib import Path
from typing import Any

from guardrl.node_runner import NodeSession, param_text, simulated_runs

__all__ = ["RosSession", "ros_python", "simulated_runs"]


def ros_python() -> Path:
    """The interpreter the nodes run under: ``$GUARDRL_ROS_PYTHON``, else the checkout's ``.venv-ros``."""
    env = os.environ.get("GUARDRL_ROS_PYTHON")
    return Path(env) if env else Path(__file__).resolve().parents[3] / ".venv-ros" / "bin" / "python"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class RosSession(NodeSession):
    """A ``roscore`` on a free port of 127.0.0.1 and every process started against it."""

    package = "guardrl.ros1"
    bag_suffix = ".bag"

    def __init__(self, folder: str | Path, python: str | Path | None = None, timeout: float = 20.0) -> None:
        python = Path(python) if python else ros_python()
        if shutil.which("roscore") is None or not python.exists():
            raise RuntimeError(f"ROS 1 is not installed here (roscore on PATH, {python}): bash scripts/setup-ros.sh")
        port = _free_port()
        env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
               "ROS_HOME": str(Path(folder) / "ros_home")}
        env.pop("ROS_HOSTNAME", None)
        super().__init__(folder, python, env)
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

    def node_args(self, ns: str, params: dict[str, Any]) -> tuple[list[str], dict[str, str]]:
        """Private parameters ``_key:=value``; the namespace from ``ROS_NAMESPACE``."""
        return [f"_{k}:={param_text(v)}" for k, v in params.items()], ({"ROS_NAMESPACE": ns} if ns else {})
