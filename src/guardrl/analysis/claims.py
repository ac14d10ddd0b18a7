"""The paper's findings tested by the rules fixed before any full run (SPEC section 6).

Pandas in, pandas out. :func:`claims` reads the tables the DAG already writes (per-episode
evaluations, per-seed value grids, the trajectory table) and gives one row per finding: the
statistic's value, its bootstrap 95% interval, the number of samples and the verdict:

- *reproduced*: the whole interval lies on the claimed side of the threshold;
- *not reproduced*: it lies wholly on the other side (the threshold itself counts as the
  other side: "> 0" is not reproduced by an interval [0, 0]);
- *inconclusive*: it straddles the threshold;
- *not computed*: the tables lack what the statistic needs (a method the scale leaves out, a
  value map of a step the run did not snapshot); the row says which.

Statistics. "Final window": the evaluations in the last 20% of training steps (step > 0.8 T).
Per seed, the mean over the window's evaluations of that evaluation's per-episode mean; then
the mean over seeds with a BCa bootstrap interval over seeds (``scipy.stats.bootstrap``, seeded).
A difference of two methods is the difference of their seed means with an unpaired bootstrap
interval; a difference of the two modes of one method is the mean of per-seed differences.
Where BCa is undefined (a sample without variation gives a zero-width interval; BCa's
jackknife can also fail on ties), the percentile interval is used; F6a's correlation always
uses it (see :func:`_value_claims`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd
from scipy import stats

__all__ = ["CLAIMS", "COLUMNS", "Claim", "budget_claims", "by_variant", "claims", "in_final_window", "markdown",
           "one_sample", "verdict"]

#: Columns of the claims table.
COLUMNS = ("id", "finding", "statistic", "claimed", "threshold", "value", "ci_low", "ci_high", "n", "verdict", "note")

#: Bootstrap settings of every interval (fixed: the verdicts are reproducible).
N_RESAMPLES = 2000
RANDOM_STATE = 20261213


@dataclass(frozen=True)
class Claim:
    """One finding of the paper and its pre-stated rule."""

    id: str
    finding: str
    statistic: str
    side: str
    """"<" or ">": where the claimed values lie."""
    threshold: float


CLAIMS = (
    Claim("F1a", "SAC fails to reach the goal", "sac, w/ CBF, return, final window", "<", 2.0),
    Claim("F1b", "SAC collides w/o CBF", "sac, w/o CBF, return, final window", "<", 0.0),
    Claim("F2a", "CBF Filter learns to reach the goal", "cbf_filter w/ CBF return, final window", ">", 5.0),
    Claim("F2b", "... better than SAC", "cbf_filter minus sac, w/ CBF return, final window", ">", 0.0),
    Claim("F2c", "... but collides once the CBF is removed",
          "cbf_filter w/o CBF minus w/ CBF return, final window (paired)", "<", 0.0),
    Claim("F3a", "CBF Reward fails to reach the goal", "cbf_reward w/ CBF return, final window", "<", 2.0),
    Claim("F3b", "CBF Reward collides w/o CBF", "cbf_reward w/o CBF return, final window", "<", 0.0),
    Claim("F4a", "CBF Decay learns to reach the goal", "cbf_decay w/ CBF return, final window", ">", 5.0),
    Claim("F4b", "... and keeps it w/o CBF", "cbf_decay w/o CBF return, final window", ">", 5.0),
    Claim("F4c", "... the best of the four w/o CBF", "cbf_decay minus cbf_filter, w/o CBF return, final window",
          ">", 0.0),
    Claim("F4d", "... faster than CBF Filter",
          "first evaluation step with w/ CBF return >= 5.0, as a fraction of T (1.0 if never); "
          "cbf_decay minus cbf_filter", "<", 0.0),
    Claim("F5", "CBF Decay's activations fall towards 0", "cbf_decay w/ CBF share of steps in the zone, final window",
          "<", 0.01),
    Claim("F6a", "goal-reaching phase: Decay at 20% of T has the value map of Filter at T",
          "Pearson correlation over grid cells of the seed-averaged maps (facing the obstacle)", ">", 0.8),
    Claim("F6b", "avoidance phase: Decay at T values the obstacle low",
          "cbf_decay at T, facing the obstacle: mean value inside the obstacle minus outside", "<", 0.0),
    Claim("F6c", 'Filter is "unaware" of the obstacle "when the agent faces the goal"',
          "inside-minus-outside contrast facing the goal at T: cbf_filter's minus cbf_decay's", ">", 0.0),
    Claim("F7", "CBF Decay recovers from collisions",
          "cbf_decay w/o CBF, final window: share of episodes that collide and then reach the goal", ">", 0.0),
    Claim("F8", "sim and real trajectories agree",
          "share of paired starts (all methods, w/o CBF) whose outcome agrees (bootstrap over starts)", ">", 0.8),
)


def verdict(side: str, threshold: float, low: float, high: float) -> str:
    """The pre-stated verdict of an interval against a claim's side and threshold."""
    if not (np.isfinite(low) and np.isfinite(high)):
        return "not computed"
    if side == ">":
        return "reproduced" if low > threshold else ("not reproduced" if high <= threshold else "inconclusive")
    if side == "<":
        return "reproduced" if high < threshold else ("not reproduced" if low >= threshold else "inconclusive")
    raise ValueError(f"side must be '<' or '>', got {side!r}")


# -- intervals ---------------------------------------------------------------------------------


def _interval(samples: tuple[np.ndarray, ...], statistic: Callable, vectorized: bool = True,
              methods: tuple[str, ...] = ("BCa", "percentile")) -> tuple[float, float]:
    if all(len(s) >= 2 and np.all(s == s[0]) for s in samples) \
            or any(len(s) < 2 for s in samples):
        value = float(statistic(*samples))
        return value, value
    for method in methods:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = stats.bootstrap(samples, statistic, n_resamples=N_RESAMPLES, method=method, vectorized=vectorized,
                                  random_state=np.random.default_rng(RANDOM_STATE), axis=0)
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if np.isfinite(low) and np.isfinite(high):
            return low, high
    return float("nan"), float("nan")


def _mean(a, axis=-1):
    return np.mean(a, axis=axis)


def _diff(a, b, axis=-1):
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def one_sample(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high) over one sample (seeds, or starts)."""
    values = np.asarray(values, dtype=float)
    return (float(values.mean()), *_interval((values,), _mean))


def two_sample(a: np.ndarray, b: np.ndarray) -> tuple[float, float, float]:
    """(mean(a) - mean(b), low, high), resampling a and b independently."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return (float(a.mean() - b.mean()), *_interval((a, b), _diff))


# -- the tables' statistics ------------------------------------------------------------------------


def _episode_means(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (method, seed, step, mode): per-episode means of return, zone share and recovery."""
    table = episodes.assign(recovered=(episodes["goal_reached"].astype(bool) & (episodes["collision_steps"] > 0))
                            .astype(float))
    return table.groupby(["method", "seed", "step", "mode"], as_index=False)[["return", "zone_share",
                                                                              "recovered"]].mean()


def in_final_window(steps: pd.Series, total_steps: int) -> pd.Series:
    """Whether each evaluation step lies in the final window: the last 20% of training (step > 0.8 T)."""
    return (steps > 0.8 * total_steps) & (steps <= total_steps)


def _window(evals: pd.DataFrame, total_steps: int) -> pd.DataFrame:
    """Per (method, seed, mode): the final window's mean of each per-evaluation mean."""
    part = evals[in_final_window(evals["step"], total_steps)]
    return part.groupby(["method", "seed", "mode"], as_index=False)[["return", "zone_share", "recovered"]].mean()


def _seeds(window: pd.DataFrame, method: str, mode: str, metric: str) -> pd.Series:
    part = window[(window["method"] == method) & (window["mode"] == mode)]
    return part.set_index("seed")[metric].sort_index()


def _first_reach(evals: pd.DataFrame, method: str, total_steps: int, level: float = 5.0) -> pd.Series:
    part = evals[(evals["method"] == method) & (evals["mode"] == "with_cbf") & (evals["step"] <= total_steps)]
    out = {}
    for seed, runs in part.groupby("seed"):
        reached = runs.loc[runs["return"] >= level, "step"]
        out[seed] = float(reached.min() / total_steps) if len(reached) else 1.0
    return pd.Series(out, dtype=float).sort_index()


def _maps(values: pd.DataFrame, method: str, step: int, facing: str) -> tuple[np.ndarray, np.ndarray]:
    """(seeds x cells values, cells' in_obstacle flags), cells in a fixed (x, y) order."""
    part = values[(values["method"] == method) & (values["step"] == step) & (values["facing"] == facing)]
    if part.empty:
        return np.empty((0, 0)), np.empty(0, dtype=bool)
    wide = part.pivot_table(index="seed", columns=["x", "y"], values="value").sort_index(axis=1)
    flags = part.drop_duplicates(["x", "y"]).set_index(["x", "y"])["in_obstacle"].reindex(wide.columns)
    return wide.to_numpy(), flags.to_numpy(dtype=bool)


def _contrast(maps: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Per seed: mean value inside the obstacle minus mean value outside it."""
    return maps[:, inside].mean(axis=1) - maps[:, ~inside].mean(axis=1)


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.corrcoef(a.mean(axis=0), b.mean(axis=0))[0, 1])


def claims(episodes: pd.DataFrame, values: pd.DataFrame | None, trajectories: pd.DataFrame | None,
           total_steps: int) -> pd.DataFrame:
    """The claims table of SPEC section 6 for a run of ``total_steps`` training steps (T).

    ``episodes``: the evaluation table (one row per episode: method, seed, step, mode, return,
    goal_reached, collision_steps, zone_share); ``values``: per-seed value grids (method, seed,
    step, facing, x, y, in_obstacle, value); ``trajectories``: the w/o CBF trajectory table
    (method, plant, start, outcome). A None table leaves its claims not computed.
    """
    evals = _episode_means(episodes)
    window = _window(evals, total_steps)
    results: dict[str, tuple] = {}

    def seeds(method, mode, metric="return"):
        return _seeds(window, method, mode, metric)

    def single(cid, method, mode, metric="return"):
        s = seeds(method, mode, metric)
        results[cid] = (*one_sample(s.to_numpy()), str(len(s))) if len(s) else _missing(f"no {method} {mode} runs")

    def between(cid, a, b, mode):
        sa, sb = seeds(a, mode), seeds(b, mode)
        results[cid] = ((*two_sample(sa.to_numpy(), sb.to_numpy()), f"{len(sa)} + {len(sb)}") if len(sa) and len(sb)
                        else _missing(f"needs {a} and {b}"))

    single("F1a", "sac", "with_cbf")
    single("F1b", "sac", "without_cbf")
    single("F2a", "cbf_filter", "with_cbf")
    between("F2b", "cbf_filter", "sac", "with_cbf")
    wo, w = seeds("cbf_filter", "without_cbf"), seeds("cbf_filter", "with_cbf")
    paired = (wo - w).dropna()
    results["F2c"] = (*one_sample(paired.to_numpy()), str(len(paired))) if len(paired) else _missing("no cbf_filter runs")
    single("F3a", "cbf_reward", "with_cbf")
    single("F3b", "cbf_reward", "without_cbf")
    single("F4a", "cbf_decay", "with_cbf")
    single("F4b", "cbf_decay", "without_cbf")
    between("F4c", "cbf_decay", "cbf_filter", "without_cbf")
    rd, rf = _first_reach(evals, "cbf_decay", total_steps), _first_reach(evals, "cbf_filter", total_steps)
    results["F4d"] = ((*two_sample(rd.to_numpy(), rf.to_numpy()), f"{len(rd)} + {len(rf)}") if len(rd) and len(rf)
                      else _missing("needs cbf_decay and cbf_filter"))
    single("F5", "cbf_decay", "with_cbf", "zone_share")
    results.update(_value_claims(values, total_steps))
    single("F7", "cbf_decay", "without_cbf", "recovered")
    results["F8"] = _trajectory_claim(trajectories)

    rows = []
    for c in CLAIMS:
        value, low, high, n, *note = results[c.id]
        rows.append({"id": c.id, "finding": c.finding, "statistic": c.statistic, "claimed": f"{c.side} {c.threshold:g}",
                     "threshold": c.threshold, "value": value, "ci_low": low, "ci_high": high, "n": n,
                     "verdict": verdict(c.side, c.threshold, low, high), "note": note[0] if note else ""})
    return pd.DataFrame(rows, columns=list(COLUMNS))


def _missing(why: str) -> tuple:
    return float("nan"), float("nan"), float("nan"), "0", why


def _value_claims(values: pd.DataFrame | None, total_steps: int) -> dict[str, tuple]:
    out: dict[str, tuple] = {}
    early = int(round(0.2 * total_steps))
    if values is None:
        return {cid: _missing("no value grids") for cid in ("F6a", "F6b", "F6c")}
    decay_early, _ = _maps(values, "cbf_decay", early, "obstacle")
    filter_late, _ = _maps(values, "cbf_filter", total_steps, "obstacle")
    if decay_early.size and filter_late.size:
        value = _correlation(decay_early, filter_late)

        def resampled(i, j):  # resample seeds (rows) of each method, average, correlate
            return _correlation(decay_early[i.astype(int)], filter_late[j.astype(int)])

        # Percentile, not BCa: a resample repeats seeds, so its averaged maps are noisier and their
        # correlation is biased low; BCa's bias correction then runs to the edge of the bootstrap
        # distribution and the interval collapses (docs/paper-to-code.md, section 6).
        low, high = _interval((np.arange(len(decay_early)), np.arange(len(filter_late))), resampled, vectorized=False,
                              methods=("percentile",))
        out["F6a"] = (value, low, high, f"{len(decay_early)} + {len(filter_late)}")
    else:
        out["F6a"] = _missing(f"needs cbf_decay maps at step {early} and cbf_filter maps at step {total_steps}")
    decay_late, inside = _maps(values, "cbf_decay", total_steps, "obstacle")
    if decay_late.size:
        out["F6b"] = (*one_sample(_contrast(decay_late, inside)), str(len(decay_late)))
    else:
        out["F6b"] = _missing(f"needs cbf_decay maps at step {total_steps}")
    filter_goal, inside_f = _maps(values, "cbf_filter", total_steps, "goal")
    decay_goal, inside_d = _maps(values, "cbf_decay", total_steps, "goal")
    if filter_goal.size and decay_goal.size:
        cf, cd = _contrast(filter_goal, inside_f), _contrast(decay_goal, inside_d)
        out["F6c"] = (*two_sample(cf, cd), f"{len(cf)} + {len(cd)}")
    else:
        out["F6c"] = _missing(f"needs cbf_filter and cbf_decay maps facing the goal at step {total_steps}")
    return out


def _trajectory_claim(trajectories: pd.DataFrame | None) -> tuple:
    if trajectories is None or trajectories.empty:
        return _missing("no trajectory table")
    runs = trajectories.drop_duplicates(["method", "plant", "start"]).pivot_table(
        index=["method", "start"], columns="plant", values="outcome", aggfunc="first")
    if not {"sim", "real"} <= set(runs.columns):
        return _missing("needs sim and real runs")
    runs = runs.dropna(subset=["sim", "real"])
    agree = (runs["sim"] == runs["real"]).to_numpy(dtype=float)
    return (*one_sample(agree), f"{len(agree)} starts")


def budget_claims(episodes: pd.DataFrame, values: pd.DataFrame | None, trajectories: pd.DataFrame | None,
                  steps: list[int], total_steps: int) -> pd.DataFrame:
    """The claims at each evaluation step of a run, as if training had stopped there (T = step).

    The final window moves with the budget; F6's maps need snapshots at 20% and 100% of it;
    the trajectories exist only for the final policy, so F8 is computed at ``total_steps`` only.
    """
    parts = []
    for step in steps:
        table = claims(episodes[episodes["step"] <= step], values, trajectories if step == total_steps else None,
                       step)
        table.insert(0, "budget", step)
        parts.append(table)
    return pd.concat(parts, ignore_index=True)


def markdown(table: pd.DataFrame) -> str:
    """The claims table as Markdown: id, finding, claimed, value [95% interval], n, verdict."""
    shown = pd.DataFrame({
        "id": table["id"], "finding": table["finding"], "claimed": table["claimed"],
        "value [95% CI]": [("n/a" if not np.isfinite(v) else f"{v:.3g} [{lo:.3g}, {hi:.3g}]")
                           for v, lo, hi in zip(table["value"], table["ci_low"], table["ci_high"])],
        "n": table["n"], "verdict": table["verdict"],
    })
    notes = [f"- {i}: {n}" for i, n in zip(table["id"], table["note"]) if isinstance(n, str) and n]
    return shown.to_markdown(index=False) + "\n" + ("\n" + "\n".join(notes) + "\n" if notes else "")


def by_variant(tables: dict[str, pd.DataFrame]) -> str:
    """The claims of several variants side by side, as Markdown: one row per finding, one
    column per variant, each cell "verdict: value [95% interval]"."""
    first = next(iter(tables.values()))
    shown = pd.DataFrame({"id": first["id"], "claimed": first["claimed"]})
    for name, table in tables.items():
        table = table.set_index("id").loc[first["id"]]
        shown[name] = [f"{v}: n/a" if not np.isfinite(x) else f"{v}: {x:.3g} [{lo:.3g}, {hi:.3g}]"
                       for v, x, lo, hi in zip(table["verdict"], table["value"], table["ci_low"], table["ci_high"])]
    counts = {name: t["verdict"].value_counts() for name, t in tables.items()}
    lines = [f"- {name}: " + ", ".join(f"{c[v]} {v}" for v in ("reproduced", "not reproduced", "inconclusive",
                                                                  "not computed") if v in c)
             for name, c in counts.items()]
    return shown.to_markdown(index=False) + "\n\n" + "\n".join(lines) + "\n"
