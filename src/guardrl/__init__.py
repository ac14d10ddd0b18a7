"""guardrl: control barrier functions as safety instructors for SAC (a paper replication)."""

from __future__ import annotations

import logging

from gymnasium.envs.registration import register, registry

from guardrl.cbf import CBFParams, barrier, safe_action
from guardrl.env import ENV_ID, UnicycleObstacleEnv

__version__ = "0.1.0"

__all__ = ["CBFParams", "ENV_ID", "UnicycleObstacleEnv", "barrier", "safe_action"]

logging.getLogger(__name__).addHandler(logging.NullHandler())

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="guardrl.env:UnicycleObstacleEnv")
