"""guardrl: control barrier functions as safety instructors for SAC (a paper replication)."""

from __future__ import annotations

# First: hold every numerical library to one instruction set before any of them loads
# (guardrl.kernels imports only the standard library).
from guardrl.kernels import pin as _pin

_pin()

import logging  # noqa: E402

from gymnasium.envs.registration import register, registry  # noqa: E402

from guardrl.cbf import CBFParams, barrier, safe_action  # noqa: E402
from guardrl.env import ENV_ID, UnicycleObstacleEnv  # noqa: E402

__version__ = "0.1.0"

__all__ = ["CBFParams", "ENV_ID", "UnicycleObstacleEnv", "barrier", "safe_action"]

logging.getLogger(__name__).addHandler(logging.NullHandler())

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="guardrl.env:UnicycleObstacleEnv")
