"""The ROS 2 session: a DDS domain of its own on this host, and the nodes started in it.

This module imports no ROS: it runs under guardrl's own environment and starts the nodes under
``.venv-ros2``. Every node gets the environment the wheels need, set here rather than by the
user: ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` (the one middleware installed),
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (discovery stays on this host: Jazzy's setting,
``ROS_LOCALHOST_ONLY`` before it), a ``ROS_DOMAIN_ID`` no other guardrl session on this host
holds (an advisory lock per domain under the temporary folder), and ``ROS_LOG_DIR`` in the
session's folder. :func:`guardrl.node_runner.simulated_runs` drives the loop on it.
"""

from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path
from typing import Any

from guardrl.node_runner import NodeSession, param_text, simulated_runs

__all__ = ["DOMAINS", "Ros2Session", "ros2_env", "ros2_python", "simulated_runs"]

#: The domain ids a session may take (Linux's safe range for DDS's ports is 0-101; 0, the
#: default, is left to a real robot's graph).
DOMAINS = range(1, 101)


def ros2_python() -> Path:
    """The interpreter the nodes run under: ``$GUARDRL_ROS2_PYTHON``, else the checkout's ``.venv-ros2``."""
    env = os.environ.get("GUARDRL_ROS2_PYTHON")
    return Path(env) if env else Path(__file__).resolve().parents[3] / ".venv-ros2" / "bin" / "python"


def ros2_env(domain: int, log_dir: str | Path) -> dict[str, str]:
    """What a node needs in its environment to join domain ``domain`` on this host only."""
    return {"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(domain), "ROS_LOG_DIR": str(log_dir)}


def _take_domain():
    """A domain id no other guardrl session on this host holds, and the lock that holds it."""
    for domain in DOMAINS:
        lock = open(Path(tempfile.gettempdir()) / f"guardrl-ros2-domain-{domain}.lock", "w")
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return domain, lock
        except OSError:
            lock.close()
    raise RuntimeError(f"every ROS 2 domain in {DOMAINS} is held by another guardrl session on this host")


class Ros2Session(NodeSession):
    """Nodes in a DDS domain of their own on this host (no master: DDS discovers them)."""

    package = "guardrl.ros2"
    bag_suffix = ""  # a ROS 2 bag is a folder
    # Ten rclpy processes starting at once on two cores, and their DDS discovery, took up to 5 s:
    # with 4 s, two of ten runs once stopped on stale_pose in their first second (poses 0.35 s late).
    arm_after = 8.0

    def __init__(self, folder: str | Path, python: str | Path | None = None) -> None:
        python = Path(python) if python else ros2_python()
        if not python.exists():
            raise RuntimeError(f"ROS 2 is not installed here ({python}): bash scripts/setup-ros2.sh")
        self.domain, self._lock = _take_domain()
        env = {k: v for k, v in os.environ.items() if not k.startswith(("ROS_", "RMW_", "FASTRTPS_", "FASTDDS_"))}
        super().__init__(folder, python, env | ros2_env(self.domain, Path(folder) / "ros_log"))

    def node_args(self, ns: str, params: dict[str, Any]) -> tuple[list[str], dict[str, str]]:
        """``--ros-args -r __ns:=<ns> -p key:=value ...``; ``params_file=`` adds ``--params-file``."""
        args = ["--ros-args"] + (["-r", f"__ns:={ns}"] if ns else [])
        params = dict(params)
        if "params_file" in params:
            args += ["--params-file", str(params.pop("params_file"))]
        for k, v in params.items():
            args += ["-p", f"{k}:={param_text(v)}"]
        return args, {}

    def close(self, grace: float = 15.0) -> None:
        super().close(grace)
        if not self._lock.closed:
            self._lock.close()
