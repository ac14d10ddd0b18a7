"""The "real" plants of the sim2real runs, by name: the one place a plant kind is defined.

A plant is a :class:`guardrl.rollout.World` built from a config and a seed (its noise's).
The config's ``plant`` names one (the schema's enum is this registry's names); the trajectory
figure's "real" runs, the robot's collision check and the plant benchmark build it here.
Adding a plant kind is a module with its model (and, if it has tunable parameters, their
dataclass) and an entry here: a config then names it (``plant: <name>``) and sets its parameters
under ``plant_params`` (checked against ``PlantSpec.params`` by :mod:`guardrl.config_loader`); the
trajectory stage reads both, so a change reruns the trajectory jobs. :func:`register_plant` adds
one at run time, as the tests' fake plant does.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from guardrl.config import Config
    from guardrl.rollout import World

__all__ = ["PLANTS", "PlantSpec", "make_plant", "plant_names", "register_plant"]


@dataclass(frozen=True)
class PlantSpec:
    """One kind of "real" plant."""

    name: str
    """Its name, as in configs (``plant: <name>``)."""
    make: Callable[["Config", int], "World"]
    """The plant of a config (its parameters: ``cfg.robot``, or :meth:`params_of`), its noise drawn from ``seed``."""
    params: type | None = None
    """The dataclass of its tunable parameters, set under the config's ``plant_params`` (None: none)."""

    def param_names(self) -> tuple[str, ...]:
        """The names ``plant_params`` may set for this plant."""
        return tuple(f.name for f in fields(self.params)) if self.params is not None else ()

    def params_of(self, cfg: "Config"):
        """This plant's parameters in ``cfg`` (its dataclass over ``cfg.plant_params``; None if it has none)."""
        return self.params(**cfg.plant_params) if self.params is not None else None


def _skid_steer(cfg: "Config", seed: int) -> "World":
    from guardrl.robots.skid_steer import SkidSteerPlant
    from guardrl.rollout import Plant

    return Plant(SkidSteerPlant(cfg.robot, seed=seed))


#: The plants, by name (the config's default, ``guardrl.config.DEFAULT_PLANT``, among them).
PLANTS: dict[str, PlantSpec] = {
    p.name: p for p in (PlantSpec("skid_steer", _skid_steer),)
}


def plant_names() -> tuple[str, ...]:
    """The names of the registered plants, in registry order."""
    return tuple(PLANTS)


def register_plant(spec: PlantSpec) -> None:
    """Add (or replace) a plant kind; configs validated afterwards accept its name."""
    PLANTS[spec.name] = spec


def make_plant(cfg: "Config", seed: int = 0) -> "World":
    """The plant ``cfg.plant`` names, built from the config, its noise seeded with ``seed``."""
    try:
        spec = PLANTS[cfg.plant]
    except KeyError:
        raise ValueError(f"unknown plant {cfg.plant!r}; expected one of {list(PLANTS)}") from None
    return spec.make(cfg, seed)
