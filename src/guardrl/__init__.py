"""guardrl: control barrier functions as safety instructors for SAC (a paper replication).

Importing the package imports nothing but :mod:`guardrl.kernels` (the standard library only),
which holds every numerical library to one instruction set before any of them loads: so
``import guardrl.analysis.claims`` loads no gymnasium, env or torch. The env's gymnasium id is
registered as gymnasium loads, before or after guardrl (:mod:`guardrl.gym_id`), so
``gym.make("guardrl/UnicycleObstacle-v0")`` works after ``import guardrl``; the names below load
on first use.
"""

from __future__ import annotations

import logging
from importlib import import_module
from typing import Any

# First: hold every numerical library to one instruction set before any of them loads.
from guardrl.kernels import pin as _pin

_pin()

from guardrl.gym_id import register_when_gymnasium_loads as _register  # noqa: E402  (after the pin)

_register()

__version__ = "0.1.0"

#: Names the package offers, loaded from their modules on first use.
_LAZY = {"CBFParams": "guardrl.cbf", "barrier": "guardrl.cbf", "safe_action": "guardrl.cbf",
         "ENV_ID": "guardrl.gym_id", "UnicycleObstacleEnv": "guardrl.env"}

__all__ = sorted(_LAZY)

logging.getLogger(__name__).addHandler(logging.NullHandler())


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'guardrl' has no attribute {name!r}")
