"""The pipeline's stages: what each job computes, as a function whose signature names the config
sections it reads.

A stage's parameters are config sections, named and typed as :class:`~guardrl.config.Config`
names and types them (``env: EnvConfig``, ``train: TrainConfig``, ``plant: str``, ...); its body is
its docstring (the job's script does the work). That signature is the one statement of what
decides a stage's numbers: :data:`guardrl.identity.DECIDED_BY` is read from it, the
workflow hands a job exactly those sections as its params (so changing one reruns the job and
nothing else does), and a run folder's record is checked against the train stage's.

A job builds its config with :func:`config_of` from the sections its rule got: a missing or an
extra section is an error, and the :class:`~guardrl.config.Config` it gets holds only its
stage's sections: reading any other one raises :class:`SectionNotAnInput` (never a default
standing in for the scale's value). The job (``workflow/scripts/<rule>.py``) then calls the code
that does the work with it; a test checks that each rule's params and its script name one stage.

This module declares; it imports only :mod:`guardrl.config`, so everything may read it.
"""

from __future__ import annotations

import inspect
from dataclasses import fields, replace
from typing import Any, Callable

from guardrl.config import (CBFParams, Config, ConfigError, EnvConfig, EvalConfig, SACConfig, SkidSteerParams, TrainConfig,
                            SCALE_KEYS, TrajectoryConfig, ValuesConfig, section_from_dict)

__all__ = ["CLAIMS_VALUE_METHODS", "SECTIONS", "STAGES", "SectionNotAnInput", "config_of", "decided_sections", "stage"]

#: Every stage, by name (filled by :func:`stage`).
STAGES: dict[str, Callable[..., Any]] = {}

#: The config sections a stage may name (every field of :class:`Config` but the scale's shape, :data:`SCALE_KEYS`).
SECTIONS = tuple(f.name for f in fields(Config) if f.name not in SCALE_KEYS)


class SectionNotAnInput(ConfigError):
    """A stage read a config section that its signature does not name."""


class _Absent:
    """Stands in a stage's :class:`Config` for a section the stage does not name: any use raises
    (:meth:`Config.to_dict` leaves it out)."""

    absent_section = True

    def __init__(self, section: str, stage: str) -> None:
        object.__setattr__(self, "_where", (section, stage))

    def _refuse(self, *_: Any, **__: Any):
        section, name = object.__getattribute__(self, "_where")
        raise SectionNotAnInput(f"stage {name!r} read config section {section!r}, which is not among its inputs: "
                                f"name it in guardrl.stages.{name}'s signature (its identity and its rule's params "
                                "follow)")

    def __getattr__(self, _name: str):
        self._refuse()

    __hash__ = __eq__ = __str__ = __iter__ = __bool__ = __len__ = __getitem__ = __deepcopy__ = _refuse  # type: ignore[assignment]

    def __repr__(self) -> str:
        section, name = object.__getattribute__(self, "_where")
        return f"<{section}: not an input of stage {name}>"


def stage(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Register ``fn`` as a stage; its positional parameters must be config sections."""
    for p in _section_params(fn):
        if p.name not in SECTIONS:
            raise TypeError(f"stage {fn.__name__}: positional parameter {p.name!r} is not a config section "
                            f"({', '.join(SECTIONS)}); make job arguments keyword-only")
    STAGES[fn.__name__] = fn
    return fn


def _section_params(fn: Callable[..., Any]) -> list[inspect.Parameter]:
    return [p for p in inspect.signature(fn).parameters.values()
            if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]


def decided_sections(name: str) -> tuple[str, ...]:
    """The config sections that decide stage ``name``'s numbers: its signature's positional parameters."""
    try:
        fn = STAGES[name]
    except KeyError:
        raise ValueError(f"unknown stage {name!r}; expected one of {list(STAGES)}") from None
    return tuple(p.name for p in _section_params(fn))


def config_of(name: str, sections: dict[str, Any]) -> Config:
    """A :class:`Config` holding exactly stage ``name``'s sections (typed); every other section
    refuses to be read (:class:`SectionNotAnInput`)."""
    wanted = decided_sections(name)
    missing = [s for s in wanted if s not in sections]
    extra = [s for s in sections if s not in wanted]
    if missing or extra:
        raise ConfigError(f"stage {name!r} takes the config sections {list(wanted)}; "
                          + "; ".join(filter(None, [f"missing {missing}" if missing else "",
                                                    f"not its inputs {extra}" if extra else ""])))
    typed = {s: section_from_dict(s, v) for s, v in sections.items()}
    absent = {s: _Absent(s, name) for s in SECTIONS if s not in typed}
    return replace(Config(), **typed, **absent)


# -- the stages: their signatures are the statement; the jobs do the work ----------------------


@stage
def train(env: EnvConfig, cbf: CBFParams, sac: SACConfig, train: TrainConfig) -> None:
    """Train one method on a chunk of seeds, resuming from checkpoints (:func:`guardrl.train.train_seeds`)."""


@stage
def evaluate(env: EnvConfig, cbf: CBFParams, sac: SACConfig, train: TrainConfig, evaluation: EvalConfig) -> None:
    """Every snapshot of a run, with and without the CBF, on the pinned scenarios (:func:`guardrl.evaluate.evaluate_run`)."""


@stage
def values(env: EnvConfig, cbf: CBFParams, sac: SACConfig, train: TrainConfig, values: ValuesConfig) -> None:
    """The critic's value maps of a run at the heatmap snapshots (:func:`guardrl.values.run_values`)."""


@stage
def trajectories(env: EnvConfig, cbf: CBFParams, sac: SACConfig, train: TrainConfig, values: ValuesConfig,
                 trajectories: TrajectoryConfig, plant: str, plant_params: dict, robot: SkidSteerParams) -> None:
    """One method's runs from the starts facing the obstacle, simulated and on the plant
    (:func:`guardrl.trajectories.run_trajectories`)."""


@stage
def export(env: EnvConfig, cbf: CBFParams, sac: SACConfig, train: TrainConfig) -> None:
    """A run's final policy as NumPy weights with its env and CBF, and as TorchScript (:mod:`guardrl.export`)."""


@stage
def front_page_table(env: EnvConfig, cbf: CBFParams, values: ValuesConfig) -> None:
    """The front page's rollouts of a hand-written policy under each guardrail (:func:`guardrl.front_page.front_page_rollouts`)."""


@stage
def robot_table(env: EnvConfig, cbf: CBFParams, values: ValuesConfig) -> None:
    """The robot's recorded runs and their simulations (:func:`guardrl.recordings.robot_trajectories`)."""


#: The methods whose value maps the claims stage reads (F6), where the scale trains them.
CLAIMS_VALUE_METHODS = ("cbf_decay", "cbf_filter")


@stage
def claims(train: TrainConfig) -> None:
    """SPEC section 6's verdicts on a variant's stored tables (:func:`guardrl.analysis.claims.claims`):
    the final window is the last fifth of ``train.total_steps``."""


@stage
def ablation_table(train: TrainConfig) -> None:
    """The ablation's final-window metrics per swept value; the window is each variant's last fifth
    of ``train.total_steps`` (:func:`guardrl.analysis.ablation.ablation_table`)."""


@stage
def budget_sweep_table(train: TrainConfig) -> None:
    """The budget sweep: each budget variant's verdicts beside its T (``train.total_steps``)."""


@stage
def claims_along_run(train: TrainConfig) -> None:
    """The verdicts of the rules that T does not change, at every evaluation step of the run."""


@stage
def reporting(train: TrainConfig) -> None:
    """The final window described as rliable and Patterson et al. ask (:mod:`guardrl.analysis.reporting`):
    IQM, performance profiles, the seeds that learn, the variance split."""


@stage
def figure_curves(env: EnvConfig, train: TrainConfig, values: ValuesConfig) -> None:
    """What the curve and heatmap figures draw with besides their tables (snapshot steps, goal, obstacle)."""


@stage
def figure_traj(env: EnvConfig, values: ValuesConfig) -> None:
    """What the trajectory figures draw with besides their tables (arena, obstacle, goal)."""


@stage
def figure_schematic(env: EnvConfig, cbf: CBFParams) -> None:
    """What the schematic figures draw (the robot, the barrier's circle)."""
