"""Typed configuration: dataclasses with SPEC's defaults, loaded from schema-validated YAML.

A scale of the pipeline (``workflow/config/<scale>.yaml``) and a single run share this format.
Everything left out of the YAML takes the defaults below. Unknown keys and bad values are
refused by the JSON schema (``guardrl/schemas/config.schema.yaml``) before any compute starts,
with the offending key named; cross-field rules are checked in :meth:`Config.check`.
"""

from __future__ import annotations

import math
import re

from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from guardrl.cbf import CBFParams
from guardrl.layout import DEFAULT_SCALE, SCALE_FOLDERS
from guardrl.robots.skid_steer import SkidSteerParams

__all__ = [
    "DEFAULT_PLANT",
    "DEFAULT_SCALE",
    "PAPER_METHODS",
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
    "read_scale",
    "schema",
    "validate",
]



#: The paper's four methods (names of :data:`guardrl.methods.REGISTRY`): a config's default.
PAPER_METHODS = ("sac", "cbf_filter", "cbf_reward", "cbf_decay")

#: The "real" plant of a config that names none (a name of :data:`guardrl.plants.PLANTS`).
DEFAULT_PLANT = "skid_steer"


#: The variant every scale has: the scale's own config.
BASE_VARIANT = "base"

#: Names a variant may not take: the implicit base, and the scale-level folders beside the
#: variants' folders in results/<scale>/.
RESERVED_VARIANT_NAMES = (BASE_VARIANT, *SCALE_FOLDERS)
#: What a budget point may change: the training length and the cadence of its evaluations and
#: checkpoints (a backend, a seed axis or a learning rate would read as an effect of T).
BUDGET_KEYS = ("train.total_steps", "train.eval_every", "train.checkpoint_every")

#: A scale's shape, not a section: what a variant may not change (every variant shares them) and
#: what no stage reads (the DAG's methods, seeds, variants and declared sweeps).
SCALE_KEYS = ("scale", "methods", "seeds", "variants", "sweeps", "budgets")


class ConfigError(ValueError):
    """A configuration that the schema or a cross-field rule refuses."""


@dataclass(frozen=True)
class EnvConfig:
    """The environment's constants (Table I): the one place their defaults are written.

    The env's constructor arguments, the ``env`` section of a config and the env's
    :meth:`UnicycleObstacleEnv.describe` all read them from here. The batched functions of this
    module (and so every backend and the rollout) take one; the CBF's QP takes its box
    (``v_min``, ``v_des``, ``omega_max``) from it, since the box is the env's action space.
    """

    arena_half_size: float = 0.75
    """Half the side (m) of the square arena centred at the origin (1.5 m x 1.5 m)."""
    agent_radius: float = 0.2
    """Radius (m) of the robot's disc."""
    obstacle_radius: float = 0.2
    """Radius (m) of the obstacle's disc."""
    goal_radius: float = 0.05
    """Radius (m) of the goal's disc."""
    dt: float = 0.1
    """Simulation time step (s)."""
    goal_reward: float = 10.0
    """Reward on reaching the goal (the episode terminates)."""
    collision_reward: float = -10.0
    """Reward on every step in collision (no termination)."""
    max_steps: int = 1000
    """Steps before truncation."""
    v_des: float = 0.2
    """Desired (fixed) linear velocity (m/s), Table I: the policy's v, and the upper bound of v."""
    omega_max: float = 0.7
    """Bound (rad/s) of the angular velocity, Table I: omega in [-omega_max, omega_max]."""
    v_min: float = 0.0
    """Lower bound (m/s) of the linear velocity (what the CBF's QP may brake to)."""

    def __post_init__(self) -> None:
        for name in ("arena_half_size", "agent_radius", "obstacle_radius", "goal_radius", "dt", "omega_max"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
        for name in ("goal_reward", "collision_reward"):
            if not math.isfinite(getattr(self, name)):
                raise ValueError(f"{name} must be a finite number, got {getattr(self, name)!r}")
        if int(self.max_steps) != self.max_steps or self.max_steps < 1:
            raise ValueError(f"max_steps must be a positive integer, got {self.max_steps!r}")
        if not (math.isfinite(self.v_min) and math.isfinite(self.v_des) and 0 <= self.v_min <= self.v_des):
            raise ValueError(f"env needs 0 <= v_min <= v_des, got v_min={self.v_min!r}, v_des={self.v_des!r}")

    @property
    def goal_distance(self) -> float:
        """Distance at which the goal counts as reached (agent and goal discs touch)."""
        return self.agent_radius + self.goal_radius

    @property
    def collision_distance(self) -> float:
        """Distance below which agent and obstacle discs overlap."""
        return self.agent_radius + self.obstacle_radius

    @property
    def obs_bound(self) -> float:
        """The observation Box's bound (m): the arena's diagonal plus the farthest an episode can drive."""
        return float(2 * math.sqrt(2) * self.arena_half_size + self.max_steps * self.v_des * self.dt)


#: The keys that moved from the ``cbf`` section to ``env`` (the speed and turn-rate limits are the
#: env's action box). A config naming them under ``cbf`` is refused; a record made before the move
#: (a run folder's ``run.yaml``, an exported policy's metadata) is read through :func:`upgrade_sections`.
MOVED_TO_ENV = ("v_des", "omega_max", "v_min")


def upgrade_sections(recorded: dict[str, Any]) -> dict[str, Any]:
    """A recorded config (or policy metadata) in today's layout: :data:`MOVED_TO_ENV` moved from
    ``cbf`` to ``env``. A record already in it comes back equal; the input is not changed."""
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in recorded.items()}
    if isinstance(out.get("cbf"), dict) and isinstance(out.get("env"), dict):
        for key in MOVED_TO_ENV:
            if key in out["cbf"]:
                out["env"][key] = out["cbf"].pop(key)
    return out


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
    """Scenario k is the env's reset with seed scenario_seed + k under the default CBF constants:
    the same for every run, whatever its CBF constants (guardrl.evaluate.scenarios)."""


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
    methods: tuple[str, ...] = PAPER_METHODS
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
    plant: str = DEFAULT_PLANT
    """The "real" plant of the sim2real runs (a name of :data:`guardrl.plants.PLANTS`)."""
    robot: SkidSteerParams = field(default_factory=SkidSteerParams)
    """The skid-steer plant's parameters (the Limo)."""
    plant_params: dict[str, Any] = field(default_factory=dict)
    """Parameters of another plant than the skid-steer (its registry row, :class:`guardrl.plants.PlantSpec`,
    says which; unknown ones are refused)."""
    variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Named partial configs, each merged over this one (an ablation); "base" is this one."""
    sweeps: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """The ablation: per swept key ("cbf.eps"), the variants that set it alone to another number."""
    budgets: tuple[str, ...] = ()
    """The budget sweep: variants (``base`` among them, if it is a point) training to different lengths."""

    def check(self) -> "Config":
        """Cross-field rules the schema cannot say; returns self."""
        t = self.train
        diagonal = 2 * math.sqrt(2) * self.env.arena_half_size
        for key in ("delta", "eps"):
            if getattr(self.cbf, key) >= diagonal:
                raise ConfigError(f"cbf.{key} ({getattr(self.cbf, key):g} m) must be shorter than the arena's diagonal "
                                  f"({diagonal:g} m, 2 sqrt(2) x env.arena_half_size): the CBF's zone would cover "
                                  "every state")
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
        if self.trajectories.seed not in self.seeds:
            raise ConfigError(f"trajectories.seed ({self.trajectories.seed}) is not one of seeds {list(self.seeds)}")
        for name in self.variants:
            if name in RESERVED_VARIANT_NAMES:  # before variant(): variant("base") is the scale itself
                raise ConfigError(f"variants.{name}: the name {name!r} is reserved ({', '.join(RESERVED_VARIANT_NAMES)})")
            self.variant(name)
        self._check_sweeps()
        return self

    def _check_sweeps(self) -> None:
        """Every declared sweep's variants set its key alone, to a number; every budget is a variant
        of its own length. A variant the ablation or the budget sweep cannot place is refused, named."""
        names = self.variant_names()
        for key, variants in self.sweeps.items():
            section, _, leaf = key.partition(".")
            if section not in SECTION_TYPES or leaf not in {f.name for f in fields(SECTION_TYPES[section])}:
                raise ConfigError(f"sweeps.{key}: no such config key")
            seen: dict[Any, str] = {}
            for v in variants:
                if v == BASE_VARIANT or v not in names:
                    raise ConfigError(f"sweeps.{key}: {v!r} is not a variant of this scale (the base is every "
                                      f"sweep's own point; variants: {names[1:]})")
                changes = self.variant_changes(v)
                value = changes.get(key)
                if set(changes) != {key} or isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise ConfigError(f"sweeps.{key}: variant {v!r} changes {changes}, not {key} alone to a number: "
                                      "the ablation cannot place it")
                if value in seen:
                    raise ConfigError(f"sweeps.{key}: variants {seen[value]!r} and {v!r} both set {key} to {value!r}: "
                                      "the ablation would show one point twice")
                seen[value] = v
        lengths: dict[int, str] = {}
        for v in self.budgets:
            if v not in names:
                raise ConfigError(f"budgets: {v!r} is not a variant of this scale ({names})")
            changed = [k for k in self.variant_changes(v) if k not in BUDGET_KEYS]
            if changed:
                raise ConfigError(f"budgets: variant {v!r} changes {changed}: a budget point differs from the others "
                                  f"in its training length alone ({', '.join(BUDGET_KEYS)})")
            t = self.variant(v).train.total_steps
            if t in lengths:
                raise ConfigError(f"budgets: variants {lengths[t]!r} and {v!r} both train {t} steps")
            lengths[t] = v

    def variant_names(self) -> list[str]:
        """``base`` and the named variants, in the scale file's order."""
        return [BASE_VARIANT, *self.variants]

    def variant(self, name: str) -> "Config":
        """The config of one variant: its overrides merged over this config (``base``: this one).

        Refuses a variant that changes the scale's methods or seeds (or names a scale or
        variants of its own), one that changes nothing, and one whose merged config is invalid.
        """
        if name == BASE_VARIANT:
            return replace(self, variants={}, sweeps={}, budgets=())
        if name not in self.variants:
            raise ConfigError(f"unknown variant {name!r}; expected one of {self.variant_names()}")
        overrides = self.variants[name]
        where = f"variants.{name}"
        for key in SCALE_KEYS:
            if key in overrides:
                raise ConfigError(f"{where}: a variant may not set {key!r} (every variant shares the scale's {key})")
        base = replace(self, variants={}, sweeps={}, budgets=()).to_dict()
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

    def sweep_points(self) -> dict[str, dict[str, Any]]:
        """Per swept key (``cbf.eps``), the variants on it and the key's value in each, base first,
        as ``sweeps:`` declares them (each variant sets its key alone: checked when the file loads)."""
        base = _leaves(self.variant(BASE_VARIANT).to_dict())
        return {key: {BASE_VARIANT: base[key], **{v: self.variant_changes(v)[key] for v in variants}}
                for key, variants in self.sweeps.items()}

    def snapshot_steps(self) -> list[int]:
        """Steps at which a run writes a policy snapshot: every eval_every, and the end."""
        return list(range(self.train.eval_every, self.train.total_steps + 1, self.train.eval_every))

    def value_steps(self) -> list[int]:
        """Snapshot steps of the value heatmaps."""
        return [int(round(f * self.train.total_steps)) for f in self.values.fractions]

    def to_dict(self) -> dict[str, Any]:
        """A plain, YAML-ready dict of every field (``variants`` only where there are some; a
        stage's config, :func:`guardrl.stages.config_of`, only its own sections)."""
        out = {f.name: _plain(asdict(v) if is_dataclass(v) else v) for f in fields(self)
               if not getattr(v := getattr(self, f.name), "absent_section", False)}
        for key in ("variants", "sweeps", "budgets"):  # a scale's structure, only where it has some
            if not out.get(key):
                out.pop(key, None)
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
    """The JSON schema of the configuration's structure (``guardrl/schemas/config.schema.yaml``); the
    registries' names join it as enums one layer above (:func:`guardrl.config_loader.schema`).

    The Snakefile validates the file's structure with Snakemake's ``validate`` against the same
    file, then builds the config through :func:`guardrl.config_loader.from_dict`.
    """
    text = resources.files("guardrl").joinpath("schemas/config.schema.yaml").read_text()
    return yaml.safe_load(text)


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    return obj


def _validator():
    """Draft 2020-12 with strict types: an integer is an int (not 400.0), a number is finite."""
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


def validate(data: dict[str, Any], source: str = "config", against: dict[str, Any] | None = None) -> None:
    """Validate ``data`` against the schema (``against``, or :func:`schema`); raise :class:`ConfigError`
    naming the bad key."""
    moved = _moved(data) if isinstance(data, dict) else []
    if moved:
        raise ConfigError(f"{source} is not a valid guardrl config:\n" + "\n".join(moved))
    validator = _validator()(against or schema())
    errors = sorted(validator.iter_errors(data), key=lambda e: list(e.absolute_path))
    if errors:
        lines = []
        for e in errors:
            where = ".".join(str(p) for p in e.absolute_path) or "<top level>"
            lines.append(f"  {where}: {e.message}")
        raise ConfigError(f"{source} is not a valid guardrl config:\n" + "\n".join(lines))


#: The config's sections that are dataclasses, by name (``plant`` is a name, the rest are the scale's).
SECTION_TYPES: dict[str, type] = {
    "env": EnvConfig,
    "cbf": CBFParams,
    "sac": SACConfig,
    "train": TrainConfig,
    "evaluation": EvalConfig,
    "values": ValuesConfig,
    "trajectories": TrajectoryConfig,
    "robot": SkidSteerParams,
}


def section_from_dict(name: str, value: Any) -> Any:
    """One section, typed: a mapping (lists read as tuples) made into its dataclass; a typed one or
    a plain value (``plant``) as it is."""
    kind = SECTION_TYPES.get(name)
    if kind is None or isinstance(value, kind):
        return value
    return kind(**{k: tuple(v) if isinstance(v, list) else v for k, v in value.items()})


def from_dict(data: dict[str, Any] | None, source: str = "config", check: bool = True,
              against: dict[str, Any] | None = None) -> Config:
    """Build a :class:`Config` from a (partial) dict, validated; missing fields take defaults.

    ``against``: the schema to validate with (default :func:`schema`, the structure; the entry
    points pass the registries' full one through :func:`guardrl.config_loader.from_dict`).
    ``check=False`` skips the cross-field rules.
    """
    data = dict(data or {})
    validate(data, source, against)
    kwargs: dict[str, Any] = {}
    try:
        for key, value in data.items():
            if key in SECTION_TYPES:
                kwargs[key] = section_from_dict(key, value)
            elif key == "sweeps":
                kwargs[key] = {k: tuple(v) for k, v in value.items()}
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


#: A scale file's key naming the scale it builds on (a file beside it): :func:`read_scale`.
EXTENDS = "extends"


def read_scale(path: str | Path) -> dict[str, Any]:
    """A scale file's mapping with ``extends: <scale>`` resolved: the named file beside it read
    first (its own ``extends`` resolved likewise), this file's keys merged over it (mappings key
    by key, lists and values replaced). A file that extends another must name its own ``scale``
    (or its results would land in the other's folder); an unknown base or a circle is refused."""
    chain: list[tuple[Path, dict[str, Any]]] = []
    path = Path(path)
    while True:
        data = read_yaml(path)
        base = data.pop(EXTENDS, None)
        chain.append((path, data))
        if base is None:
            break
        if not isinstance(base, str) or not re.fullmatch(r"[a-z][a-z0-9_-]*", base):
            raise ConfigError(f"{path}: {EXTENDS} must name a scale file beside it (a scale's name), got {base!r}")
        if "scale" not in data:
            raise ConfigError(f"{path}: a file that extends {base!r} must set its own scale (its results would "
                              f"go to {base!r}'s folder)")
        nxt = path.with_name(f"{base}.yaml")
        if any(nxt.resolve() == p.resolve() for p, _ in chain):
            raise ConfigError(f"{path}: {EXTENDS}: {base!r} makes a circle ("
                              + " -> ".join(p.stem for p, _ in chain) + f" -> {base})")
        if not nxt.exists():
            raise ConfigError(f"{path}: {EXTENDS}: {base!r}, but there is no {nxt}")
        path = nxt
    out: dict[str, Any] = {}
    for _, data in reversed(chain):
        out = _merge(out, data)
    return out


def workflow_config(scale_file: str | Path, configfiles: list[str | Path] = (),
                    overrides: dict[str, Any] | None = None) -> tuple[dict[str, Any], str]:
    """The workflow's config and a name for its source: the scale file, then each ``--configfile``
    merged over it, then each ``--config KEY=VALUE`` (a VALUE Snakemake hands over as text, a
    mapping or a list, is read as YAML and merged like a file's). Not yet validated."""
    data = read_scale(scale_file)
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
