"""Typed configuration: dataclasses with SPEC's defaults, loaded from schema-validated YAML.

A scale of the pipeline (``workflow/config/<scale>.yaml``) and a single run share this format.
Everything left out of the YAML takes the defaults below. Unknown keys and bad values are
refused by the JSON schema (``guardrl/schemas/config.schema.yaml``) before any compute starts,
with the offending key named; cross-field rules are checked in :meth:`Config.check`.
"""

from __future__ import annotations

import math

from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from guardrl.cbf import CBFParams
from guardrl.env import MOVED_TO_ENV, EnvConfig
from guardrl.layout import DEFAULT_SCALE, SCALE_FOLDERS
from guardrl.robots.skid_steer import SkidSteerParams

__all__ = [
    "DEFAULT_SCALE",
    "METHODS",
    "RESERVED_VARIANT_NAMES",
    "Config",
    "ConfigError",
    "EnvConfig",
    "EvalConfig",
    "SACConfig",
    "TrainConfig",
    "TrajectoryConfig",
    "ValuesConfig",
    "from_dict",
    "load_config",
    "schema",
    "validate",
]


from guardrl.backends import backend_names, backend_spec
from guardrl.methods import METHODS, method_names
from guardrl.plants import plant_names


#: The variant every scale has: the scale's own config.
BASE_VARIANT = "base"

#: Names a variant may not take: the implicit base, and the scale-level folders beside the
#: variants' folders in results/<scale>/.
RESERVED_VARIANT_NAMES = (BASE_VARIANT, *SCALE_FOLDERS)

#: What a variant may not change: they are the scale's, shared by every variant.
_SCALE_KEYS = ("scale", "methods", "seeds", "variants")


class ConfigError(ValueError):
    """A configuration that the schema or a cross-field rule refuses."""


@dataclass(frozen=True)
class SACConfig:
    """Soft Actor-Critic hyper-parameters: stable-baselines3's defaults (the paper gives none)."""

    learning_rate: float = 3e-4
    """Adam learning rate of actor, critics and entropy coefficient."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (transitions)."""
    learning_starts: int = 100
    """Uniformly random actions before learning starts."""
    batch_size: int = 256
    """Minibatch size of a gradient step."""
    tau: float = 0.005
    """Polyak coefficient of the target critics."""
    gamma: float = 0.99
    """Discount factor."""
    train_freq: int = 1
    """Environment steps between two rounds of gradient steps."""
    gradient_steps: int = 1
    """Gradient steps per round."""
    ent_coef: float | str = "auto"
    """Entropy coefficient, or "auto" to learn it."""
    net_arch: tuple[int, ...] = (256, 256)
    """Hidden layer sizes of actor and critics."""
    torch_threads: int = 1
    """Threads torch may use in one run (one core per job)."""


@dataclass(frozen=True)
class TrainConfig:
    """Length of a run and how often it writes snapshots and resume checkpoints."""

    total_steps: int = 5_000_000
    """Training steps T (environment steps of the whole run)."""
    eval_every: int = 100_000
    """Steps between two policy snapshots (each one is evaluated)."""
    checkpoint_every: int = 100_000
    """Steps between two full resume checkpoints (only the latest is kept; none if it is total_steps)."""
    backend: str = "sb3"
    """Training backend: "sb3" (SB3, one seed per job), "vectorized" (torch) or "jax" (compiled): N seeds per job."""
    seeds_per_job: int = 10
    """With the vectorized and jax backends: seeds one job trains at once (no number changes, but see seed_axis)."""
    seed_axis: str = "map"
    """jax on CPU: "map" (the seeds as a loop: a seed's bits whatever its batch) or "vmap" (one wide
    program, faster, but a seed's bits depend on seeds_per_job, which then joins the run's identity)."""
    device: str = "cpu"
    """Device of the learner ("cpu", or e.g. "cuda" where one exists; jax: "cpu" or "cuda[:N]")."""


@dataclass(frozen=True)
class EvalConfig:
    """Periodic evaluation of the policy snapshots."""

    episodes: int = 15
    """Pinned scenarios per snapshot and mode."""
    scenario_seed: int = 1_000_000
    """Scenario k is the env's reset with seed scenario_seed + k: the same for every run."""


@dataclass(frozen=True)
class ValuesConfig:
    """The critic value heatmaps."""

    grid: int = 20
    """Bins per side of the arena; values are taken at the bin centroids."""
    goal: tuple[float, float] = (0.5, 0.5)
    """Fixed goal position (m)."""
    obstacle: tuple[float, float] = (0.0, 0.0)
    """Fixed obstacle position (m)."""
    fractions: tuple[float, ...] = (0.2, 1.0)
    """Snapshots to map, as fractions of total_steps (1e6 and 5e6 of 5e6)."""


@dataclass(frozen=True)
class TrajectoryConfig:
    """The trajectory figure: one trained policy per method from starts facing the obstacle."""

    seed: int = 0
    """Which seed's final policy each method shows."""
    starts: int = 10
    """Number of starts."""
    radius: float = 0.65
    """Distance (m) of the starts from the obstacle (values.obstacle); the goal is values.goal."""
    arc_deg: float = 270.0
    """The starts spread over this arc (degrees), centred opposite the goal."""


@dataclass(frozen=True)
class Config:
    """A whole configuration: one scale, or the settings of one run."""

    scale: str = "custom"
    """Name of the scale; results live under results/<scale>/."""
    methods: tuple[str, ...] = field(default_factory=method_names)
    """Methods to train (names of :data:`guardrl.methods.REGISTRY`)."""
    seeds: tuple[int, ...] = tuple(range(10))
    """Seeds to train each method on."""
    env: EnvConfig = field(default_factory=EnvConfig)
    """Environment constants."""
    cbf: CBFParams = field(default_factory=CBFParams)
    """Barrier and QP parameters."""
    sac: SACConfig = field(default_factory=SACConfig)
    """SAC hyper-parameters."""
    train: TrainConfig = field(default_factory=TrainConfig)
    """Training length and checkpointing."""
    evaluation: EvalConfig = field(default_factory=EvalConfig)
    """Periodic evaluation."""
    values: ValuesConfig = field(default_factory=ValuesConfig)
    """Critic value heatmaps (and the fixed goal and obstacle of the figures)."""
    trajectories: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    """The trajectory figure."""
    plant: str = field(default_factory=lambda: plant_names()[0])
    """The "real" plant of the sim2real runs (a name of :data:`guardrl.plants.PLANTS`)."""
    robot: SkidSteerParams = field(default_factory=SkidSteerParams)
    """The skid-steer plant's parameters (the Limo)."""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Named partial configs, each merged over this one (an ablation); "base" is this one."""

    def check(self) -> "Config":
        """Cross-field rules the schema cannot say; returns self."""
        t = self.train
        diagonal = 2 * math.sqrt(2) * self.env.arena_half_size
        for key in ("delta", "eps"):
            if getattr(self.cbf, key) >= diagonal:
                raise ConfigError(f"cbf.{key} ({getattr(self.cbf, key):g} m) must be shorter than the arena's diagonal "
                                  f"({diagonal:g} m, 2 sqrt(2) x env.arena_half_size): the CBF's zone would cover "
                                  "every state")
        if t.seed_axis == "vmap" and backend_spec(t.backend).framework != "jax":
            raise ConfigError(f"train.seed_axis vmap is for a jax backend; train.backend {t.backend!r} is "
                              f"{backend_spec(t.backend).framework}")
        if t.seed_axis == "vmap" and len(self.seeds) % t.seeds_per_job:
            raise ConfigError(f"train.seed_axis vmap: the {len(self.seeds)} seeds must split into jobs of exactly "
                              f"train.seeds_per_job ({t.seeds_per_job}): a seed's bits depend on its job's size")
        if t.total_steps % t.eval_every:
            raise ConfigError(f"train.total_steps ({t.total_steps}) must be a multiple of train.eval_every ({t.eval_every})")
        if t.checkpoint_every > t.total_steps:
            raise ConfigError(f"train.checkpoint_every ({t.checkpoint_every}) must be <= train.total_steps "
                              f"({t.total_steps}): the run would never checkpoint")
        if t.checkpoint_every % t.eval_every:
            raise ConfigError(
                f"train.checkpoint_every ({t.checkpoint_every}) must be a multiple of train.eval_every ({t.eval_every})"
            )
        for f, step in zip(self.values.fractions, self.value_steps()):
            if abs(f * t.total_steps - step) > 1e-6 or step % t.eval_every:
                raise ConfigError(f"values.fractions: {f} x train.total_steps is not a snapshot step (a multiple of eval_every)")
        if backend_spec(t.backend).framework == "jax" and not (t.device == "cpu" or t.device.startswith("cuda")):
            raise ConfigError(f"train.device {t.device!r} is not one the {t.backend} backend (jax) runs on: use 'cpu' "
                              "or 'cuda[:N]'")
        if self.trajectories.seed not in self.seeds:
            raise ConfigError(f"trajectories.seed ({self.trajectories.seed}) is not one of seeds {list(self.seeds)}")
        for name in self.variants:
            if name in RESERVED_VARIANT_NAMES:  # before variant(): variant("base") is the scale itself
                raise ConfigError(f"variants.{name}: the name {name!r} is reserved ({', '.join(RESERVED_VARIANT_NAMES)})")
            self.variant(name)
        return self

    def variant_names(self) -> list[str]:
        """``base`` and the named variants, in the scale file's order."""
        return [BASE_VARIANT, *self.variants]

    def variant(self, name: str) -> "Config":
        """The config of one variant: its overrides merged over this config (``base``: this one).

        Refuses a variant that changes the scale's methods or seeds (or names a scale or
        variants of its own), one that changes nothing, and one whose merged config is invalid.
        """
        if name == BASE_VARIANT:
            return replace(self, variants={})
        if name not in self.variants:
            raise ConfigError(f"unknown variant {name!r}; expected one of {self.variant_names()}")
        overrides = self.variants[name]
        where = f"variants.{name}"
        for key in _SCALE_KEYS:
            if key in overrides:
                raise ConfigError(f"{where}: a variant may not set {key!r} (every variant shares the scale's {key})")
        base = replace(self, variants={}).to_dict()
        merged = _merge(base, overrides)
        if merged == base:
            raise ConfigError(f"{where} changes nothing: every value it sets is already the scale's")
        return from_dict(merged, source=where)

    def variant_changes(self, name: str) -> dict[str, Any]:
        """What a variant changes: ``{"section.key": value}`` for every leaf that differs from base."""
        if name == BASE_VARIANT:
            return {}
        base, mine = _leaves(self.variant(BASE_VARIANT).to_dict()), _leaves(self.variant(name).to_dict())
        return {k: v for k, v in mine.items() if base.get(k) != v}

    def snapshot_steps(self) -> list[int]:
        """Steps at which a run writes a policy snapshot: every eval_every, and the end."""
        return list(range(self.train.eval_every, self.train.total_steps + 1, self.train.eval_every))

    def value_steps(self) -> list[int]:
        """Snapshot steps of the value heatmaps."""
        return [int(round(f * self.train.total_steps)) for f in self.values.fractions]

    def run_config(self, method: str, seed: int) -> dict[str, Any]:
        """What determines one training run (:func:`guardrl.identity.run_identity`): it is recorded
        in, and checked against, its folder."""
        from guardrl.identity import run_identity

        return run_identity(self, method, seed)

    def to_dict(self) -> dict[str, Any]:
        """A plain, YAML-ready dict of every field (``variants`` only where there are some)."""
        out = _plain(asdict(self))
        if not out["variants"]:
            del out["variants"]
        return out


def _merge(base: dict[str, Any], overrides: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``overrides`` merged in: mappings key by key, everything else replaced."""
    out = dict(base)
    for key, value in overrides.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def _leaves(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"section.key": value}`` of a nested mapping (lists are leaves)."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_leaves(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def schema() -> dict[str, Any]:
    """The JSON schema of the configuration, with the names of the method and backend registries as enums.

    The Snakefile validates the file's structure with Snakemake's ``validate`` against the same
    file, then builds the config through :func:`from_dict`, which applies this full schema.
    """
    text = resources.files("guardrl").joinpath("schemas/config.schema.yaml").read_text()
    out = yaml.safe_load(text)
    out["$defs"]["method"] = {**out["$defs"]["method"], "enum": list(method_names())}
    out["properties"]["plant"] = {**out["properties"]["plant"], "enum": list(plant_names())}
    backend = out["properties"]["train"]["properties"]["backend"]
    out["properties"]["train"]["properties"]["backend"] = {**backend, "enum": list(backend_names())}
    return out


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def _validator():
    """Draft 2020-12 with strict types: an integer is an int (not 400.0), a number is finite."""
    import math

    import jsonschema

    def is_integer(checker, value):
        return isinstance(value, int) and not isinstance(value, bool)

    def is_number(checker, value):
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)

    checker = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine_many({"integer": is_integer, "number": is_number})
    return jsonschema.validators.extend(jsonschema.Draft202012Validator, type_checker=checker)


def _moved(data: dict[str, Any], prefix: str = "") -> list[str]:
    """Lines naming each key of ``data`` (and of its variants) still under ``cbf`` that moved to ``env``."""
    lines = [f"  {prefix}cbf.{key}: moved to {prefix}env.{key} (the speed and turn-rate limits are the env's action "
             "box, which the CBF's QP keeps to)"
             for key in MOVED_TO_ENV if isinstance(data.get("cbf"), dict) and key in data["cbf"]]
    variants = data.get("variants")
    for name, overrides in variants.items() if isinstance(variants, dict) else ():
        if isinstance(overrides, dict):
            lines += _moved(overrides, f"variants.{name}.")
    return lines


def validate(data: dict[str, Any], source: str = "config") -> None:
    """Validate ``data`` against the schema; raise :class:`ConfigError` naming the bad key."""
    moved = _moved(data) if isinstance(data, dict) else []
    if moved:
        raise ConfigError(f"{source} is not a valid guardrl config:\n" + "\n".join(moved))
    validator = _validator()(schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        lines = []
        for e in errors:
            where = ".".join(str(p) for p in e.absolute_path) or "<top level>"
            lines.append(f"  {where}: {e.message}")
        raise ConfigError(f"{source} is not a valid guardrl config:\n" + "\n".join(lines))


def from_dict(data: dict[str, Any] | None, source: str = "config", check: bool = True) -> Config:
    """Build a :class:`Config` from a (partial) dict, validated; missing fields take defaults.

    ``check=False`` skips the cross-field rules (for a rule that gets only the sections it
    uses, the whole config having been checked once when the workflow was parsed).
    """
    data = dict(data or {})
    validate(data, source)
    sections = {
        "env": EnvConfig,
        "cbf": CBFParams,
        "sac": SACConfig,
        "train": TrainConfig,
        "evaluation": EvalConfig,
        "values": ValuesConfig,
        "trajectories": TrajectoryConfig,
        "robot": SkidSteerParams,
    }
    kwargs: dict[str, Any] = {}
    try:
        for key, value in data.items():
            if key in sections:
                kwargs[key] = sections[key](**{k: tuple(v) if isinstance(v, list) else v for k, v in value.items()})
            elif isinstance(value, list):
                kwargs[key] = tuple(value)
            else:
                kwargs[key] = value
        cfg = Config(**kwargs)
        return cfg.check() if check else cfg
    except ConfigError as err:
        raise ConfigError(f"{source}: {err}") from None
    except ValueError as err:  # EnvConfig's and CBFParams' own checks
        raise ConfigError(f"{source}: {err}") from None


def read_yaml(path: str | Path) -> dict[str, Any]:
    """A YAML file's mapping; a one-line :class:`ConfigError` naming the file for anything else."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"config file {path} is a directory, not a YAML file")
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ConfigError(f"{path} is not valid YAML{where}: {getattr(err, 'problem', None) or err}") from None
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not a text file") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise ConfigError(f"{path} must hold a mapping, got {type(data).__name__}")
    return data


def load_config(path: str | Path, overrides: dict[str, Any] | None = None) -> Config:
    """Load a YAML config file (plus optional top-level overrides), validated."""
    data = read_yaml(path)
    data.update(overrides or {})
    return from_dict(data, source=str(path))


def workflow_config(scale_file: str | Path, configfiles: list[str | Path] = (),
                    overrides: dict[str, Any] | None = None) -> tuple[dict[str, Any], str]:
    """The workflow's config and a name for its source: the scale file, then each ``--configfile``
    merged over it, then each ``--config KEY=VALUE`` (a VALUE Snakemake hands over as text, a
    mapping or a list, is read as YAML and merged like a file's). Not yet validated."""
    data = read_yaml(scale_file)
    source = str(scale_file)
    for f in configfiles:
        data = _merge(data, read_yaml(f))
        source += f" + {f}"
    for key, value in (overrides or {}).items():
        try:
            value = _yaml_leaves(value)
        except yaml.YAMLError as err:
            raise ConfigError(f"--config {key}={value}: not valid YAML ({getattr(err, 'problem', err)})") from None
        data = _merge(data, {key: value})
        source += f" + --config {key}={value!r}"
    return data, source


def _yaml_leaves(value: Any) -> Any:
    """Snakemake hands ``--config`` values over as text, inside mappings and lists too: read each as YAML."""
    if isinstance(value, dict):
        return {k: _yaml_leaves(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_yaml_leaves(v) for v in value]
    return yaml.safe_load(value) if isinstance(value, str) else value
