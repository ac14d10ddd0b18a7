"""The figures, one row each: the plot module that draws it, the tables it reads, its caption.

The workflow makes one rule per row (``workflow/rules/figures.smk``: rule ``fig_<name>``, output
``figures/<name>.pdf`` and its PNG); a figure is its plot module (``guardrl.plots.<plot>``, whose
``draw(tables, out, cfg, scale, **options)`` gets paths and a typed config, never the Snakemake
job) and its row here. What the drawing reads from the config besides its tables is a stage's
sections (:mod:`guardrl.stages`: ``figure_curves``, ``figure_traj``, ``figure_schematic``), so a
change of them redraws it and nothing else does.

This module imports only :mod:`guardrl.layout` (the standard library only).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from importlib import import_module
from typing import Any

from guardrl.layout import T

__all__ = ["FIGURES", "Figure", "by_name", "draw"]


@dataclass(frozen=True)
class Figure:
    """One figure of the workflow."""

    name: str
    """File name without extension (figures/<name>.pdf); ``{key}`` for one figure per swept key."""
    plot: str
    """Its plot module, ``guardrl.plots.<plot>``."""
    tables: tuple[str, ...]
    """The tables it draws, in order: names under the base variant's tables/ (``{method}``: one per
    method of the scale), or the scale's tables/ where ``level`` is "scale"."""
    caption: str
    """The report's caption."""
    sections: str | None = None
    """The stage (:mod:`guardrl.stages`) whose config sections the drawing reads, if any."""
    methods: tuple[str, ...] = ()
    """Methods it needs: a scale without one of them does not make it."""
    options: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of its plot module's ``draw``."""
    level: str = "variant"
    """"variant" (the base variant's tables) or "scale" (the scale's, across variants)."""
    when: str = "always"
    """"always" (part of ``all``), "sweeps" / "budgets" (where the scale declares them) or
    "on demand" (asked for by name, e.g. the robot figure, from recordings)."""
    category: str = "Figures"
    """The report's category."""

    def key_of(self, name: str) -> str | None:
        """The swept key in ``name`` if it is one of this row's figures (``ablation_{key}``: one per
        key), "" for the row's own name, else None."""
        if name == self.name:
            return ""
        head, found, tail = self.name.partition("{key}")
        if found and name.startswith(head) and name.endswith(tail) and len(name) > len(head + tail):
            return name[len(head) : len(name) - len(tail)]
        return None


FIGURES: tuple[Figure, ...] = (
    Figure("rew_ep_length", "rew_ep_length", (T.eval_summary,),
           "Average reward per episode with the CBF filter at deployment (left), without it (middle), and the "
           "share of steps spent in the CBF zone during the w/ CBF evaluations (right), against training steps. "
           "Lines: mean over seeds; bands: bootstrap 95% confidence interval over seeds (scipy.stats.bootstrap, "
           "percentile)."),
    Figure("value_func", "value_func", (T.values.format(method="cbf_decay"), T.values.format(method="cbf_filter")),
           "Critic value min(Q1, Q2)(s, mu(s)) at the centroids of a grid over the arena, agent facing the obstacle "
           "(red circle), fixed goal (green), averaged over seeds: CBF Decay at 20% of training, CBF Filter at "
           "100%, CBF Decay at 100%. One colour scale for all panels.",
           sections="figure_curves", methods=("cbf_decay", "cbf_filter"), options={"panels": "paper"}),
    Figure("value_func_all", "value_func", (T.values,),
           "Seed-averaged critic value heatmaps of every method at both heatmap checkpoints (20% and 100% of "
           "training), one colour scale.",
           sections="figure_curves", options={"panels": "all"}),
    Figure("traj", "traj", (T.traj_without_cbf,),
           "Trajectories of one trained policy per method (seed from the config), without CBF, from starts facing "
           "the obstacle: simulated on the unicycle (dotted, stop at max steps) and \"real\" on the four-wheel "
           "skid-steer plant (solid, stop on leaving the arena). Red: hit the obstacle; green: reached the goal; "
           "orange: left the arena or ran out of steps. Dashed purple: the collision circle.",
           sections="figure_traj"),
    Figure("traj_cbf", "traj", (T.traj_with_cbf,),
           "The same policies and starts as the trajectory figure, with the CBF filter at deployment: simulated on "
           "the unicycle (dotted) and \"real\" on the skid-steer plant (solid), the CBF evaluated at the "
           "motion-capture pose. The filter keeps both out of collision.",
           sections="figure_traj"),
    Figure("unicycle", "unicycle", (),
           "The unicycle, its heading, the shifted point x' at eps ahead, the collision circle and the barrier's "
           "circle h = 0 (radius delta + eps), all drawn from the code's own CBFParams.",
           sections="figure_schematic"),
    Figure("front_page", "front_page", (T.front_page,),
           "Every guardrail (each method that uses the QP) on one real rollout of a hand-written policy that heads "
           "for the obstacle; the paper's three: CBF Filter (green) overrides the action in the zone, CBF Reward "
           "(orange) leaves it and penalises the deviation, CBF Decay (blue, beta = 0.5) blends the two. Bottom: the "
           "policy's omega and the applied one.",
           sections="figure_schematic"),
    Figure("claims_along_run", "claims_along_run", (T.claims_along_run,),
           "Verdicts along one run of length T: each finding's verdict at each evaluation step of the run, as if "
           "its evaluations had stopped there (the final window moving with the step). Only the rules whose "
           "meaning does not depend on T (SAC, CBF Filter, CBF Reward: F1-F3); CBF Decay's rules are left out "
           "because its beta falls to 0 at T, so a step of a longer run is not a shorter run (the budget sweep, "
           "``--config scale=budget``, trains each T).",
           category="Claims"),
    Figure("claims_seeds", "claims_seeds", (T.claims_seeds, T.claims),
           "The seeds behind each verdict: every rule's per-seed values (points; F8: each start's sim/real "
           "agreement, F6a: each Decay seed's early map against Filter's seed-averaged map), their mean (bar) and "
           "the rule's threshold (dashed). A mean and its interval hide what this shows: a skewed share (F5), "
           "returns capped at the goal's reward (F2a), one or two outlying seeds.",
           category="Claims"),
    Figure("performance_profiles", "performance_profiles", (T.profiles,),
           "Performance profiles (rliable): the share of each method's scores above a return threshold tau, a "
           "score being one seed's final-window mean return on one evaluation scenario; w/ CBF (left) and w/o "
           "(right). Bands: pointwise 95% stratified bootstrap (seeds resampled within scenarios). Beside the "
           "verdicts, not replacing them.",
           category="Claims"),
    Figure("budget_sweep", "budget_sweep", (T.budget_sweep,),
           "The budget sweep: CBF Decay's findings (F4a-d, F5, F7) against the training length T, each point a set "
           "of runs trained to its own T (Decay's beta reaching 0 at T), with its bootstrap 95% interval, the "
           "threshold dashed and the verdict's colour.",
           level="scale", when="budgets", category="Claims"),
    Figure("ablation_{key}", "ablation", (T.ablation,),
           "One config key swept one value at a time around the scale's base (dotted line). Per method, the seed "
           "mean and bootstrap 95% interval over the final window (the last 20% of training) of: the return w/ and "
           "w/o CBF, the share of steps taken in the CBF zone w/ and w/o CBF, the applied v / v_des in the zone w/ "
           "CBF (1: the QP never brakes), and the share of the constraint's correction carried by steering rather "
           "than braking.",
           level="scale", when="sweeps", category="Ablation"),
    Figure("traj_robot", "traj", (T.traj_robot,),
           "Runs recorded on the robot (or on the simulated Limo through ROS), from the bags under "
           "recordings/<scale>/: solid, as the policy node saw them (one pose per control tick); dotted, the "
           "unicycle simulation of the same policy from each recording's first pose. One row per deployment mode "
           "(w/o and w/ the CBF on board), one column per method. Red: hit the obstacle; green: reached the goal; "
           "orange: left the arena or ran out of time.",
           sections="figure_traj", when="on demand"),
)

_BY_NAME = {f.name: f for f in FIGURES}
if len(_BY_NAME) != len(FIGURES):
    raise ValueError("two figures share a name")


def by_name(name: str) -> Figure:
    """The figure row called ``name`` (``ablation_{key}`` for ``ablation_cbf.eps``)."""
    if name in _BY_NAME:
        return _BY_NAME[name]
    for f in FIGURES:
        if f.key_of(name) is not None:
            return f
    raise ValueError(f"unknown figure {name!r}; expected one of {[f.name for f in FIGURES]}")


def draw(name: str, tables: list[str], out: str, sections: dict[str, Any] | None, scale: str) -> None:
    """Draw figure ``name`` from its tables into ``out`` (a PDF; its PNG beside it) with its plot
    module, given its stage's config sections (checked: a missing or an extra one is refused);
    a swept figure's plot gets its key (``ablation_cbf.eps``: ``key="cbf.eps"``)."""
    fig = by_name(name)
    key = fig.key_of(name)
    options = {**fig.options, **({"key": key} if key else {})}
    cfg = None
    if fig.sections is not None:
        from guardrl.stages import config_of

        cfg = config_of(fig.sections, sections or {})
    elif sections:
        raise ValueError(f"figure {name!r} reads no config section, got {sorted(sections)}")
    import_module(f"guardrl.plots.{fig.plot}").draw(list(tables), out, cfg=cfg, scale=scale, **options)
