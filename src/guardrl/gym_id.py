"""The env's gymnasium id and its registration, with nothing heavier than the standard library.

``gym.make(ENV_ID)`` works after ``import guardrl`` whichever is imported first: gymnasium already
loaded, :func:`register` runs at once; not yet, it runs as gymnasium finishes loading (a one-shot
import hook), so ``import guardrl`` itself loads no gymnasium. Gymnasium 1.x has no plugin entry
points, so after ``import gymnasium`` alone the id is reached as ``"guardrl.env:" + ENV_ID``
(gymnasium imports the module named before the colon).
"""

from __future__ import annotations

import importlib.abc
import importlib.util
import sys
from types import ModuleType
from typing import Any

__all__ = ["ENTRY_POINT", "ENV_ID", "register", "register_when_gymnasium_loads"]

#: The env's namespaced, versioned gymnasium id.
ENV_ID = "guardrl/UnicycleObstacle-v0"
#: Where gymnasium finds the env's class.
ENTRY_POINT = "guardrl.env:UnicycleObstacleEnv"


def register(gym: ModuleType) -> None:
    """Register :data:`ENV_ID` with the gymnasium module ``gym`` (once)."""
    if ENV_ID not in gym.registry:
        gym.register(id=ENV_ID, entry_point=ENTRY_POINT)


class _OnGymnasium(importlib.abc.MetaPathFinder):
    """Finds nothing itself: wraps gymnasium's own loader so that :func:`register` runs after it."""

    def find_spec(self, name: str, path: Any, target: Any = None):
        if name != "gymnasium":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        if spec is not None and spec.loader is not None and hasattr(spec.loader, "exec_module"):
            run = spec.loader.exec_module

            def exec_module(module: ModuleType) -> None:
                run(module)
                register(module)

            spec.loader.exec_module = exec_module
        return spec


def register_when_gymnasium_loads() -> None:
    """:func:`register` now if gymnasium is loaded, else as soon as it is."""
    if "gymnasium" in sys.modules:
        register(sys.modules["gymnasium"])
    elif not any(isinstance(f, _OnGymnasium) for f in sys.meta_path):
        sys.meta_path.insert(0, _OnGymnasium())
