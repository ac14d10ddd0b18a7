"""A config checked against the registries: the methods, the backends and the plants.

:mod:`guardrl.config` is the dataclasses and the schema's structure; it imports no registry.
The registries (:mod:`guardrl.methods`, :mod:`guardrl.backends`, :mod:`guardrl.plants`) sit
above it, and this module above them all: the schema with their names as enums, the rules that
need a registry (a backend's framework, a plant's parameters), and the loaders every entry point
uses (the workflow, the CLI, the benchmarks): :func:`from_dict` and :func:`load_config`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from guardrl import config as _config
from guardrl.backends import backend_names, backend_spec
from guardrl.config import Config, ConfigError
from guardrl.methods import method_names
from guardrl.plants import PLANTS, plant_names

__all__ = ["check", "from_dict", "load_config", "schema"]


def schema() -> dict[str, Any]:
    """The JSON schema of a configuration, with the registries' names as enums (methods, plant, backend)."""
    out = _config.schema()
    out["$defs"]["method"] = {**out["$defs"]["method"], "enum": list(method_names())}
    out["properties"]["plant"] = {**out["properties"]["plant"], "enum": list(plant_names())}
    backend = out["properties"]["train"]["properties"]["backend"]
    out["properties"]["train"]["properties"]["backend"] = {**backend, "enum": list(backend_names())}
    return out


def _check_one(cfg: Config, where: str = "") -> None:
    t = cfg.train
    framework = backend_spec(t.backend).framework
    if t.seed_axis == "vmap" and framework != "jax":
        raise ConfigError(f"{where}train.seed_axis vmap is for a jax backend; train.backend {t.backend!r} is {framework}")
    if framework == "jax" and not (t.device == "cpu" or t.device.startswith("cuda")):
        raise ConfigError(f"{where}train.device {t.device!r} is not one the {t.backend} backend (jax) runs on: use "
                          "'cpu' or 'cuda[:N]'")
    spec = PLANTS[cfg.plant]
    unknown = sorted(set(cfg.plant_params) - set(spec.param_names()))
    if unknown:
        raise ConfigError(f"{where}plant_params: {unknown} are not parameters of plant {cfg.plant!r} "
                          f"({list(spec.param_names()) or 'it has none'})")


def check(cfg: Config) -> Config:
    """The rules that need a registry, on the scale and each of its variants; returns ``cfg``."""
    _check_one(cfg)
    for name in cfg.variants:
        _check_one(cfg.variant(name), f"variants.{name}: ")
    return cfg


def from_dict(data: dict[str, Any] | None, source: str = "config") -> Config:
    """:func:`guardrl.config.from_dict` with the registries' names and rules: the loader of every entry point."""
    cfg = _config.from_dict(data, source, against=schema())
    try:
        return check(cfg)
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> Config:
    """Load a YAML config file (plus optional top-level overrides), checked against the registries too."""
    data = _config.read_scale(path)
    data.update(overrides or {})
    return from_dict(data, source=str(path))
