"""The paper's findings tested by the rules fixed before any full run (SPEC section 6), round three.

Pandas in, pandas out. :func:`claims` reads the tables the DAG already writes (per-episode
evaluations, per-seed value grids, the trajectory table) and gives one row per finding: the
statistic's value, its 95% interval and the methods that made it, the number of samples, the
verdict and, for an inconclusive one, how many fresh seeds would settle it:

- *reproduced*: the interval's claimed end lies on the claimed side of the threshold;
- *not reproduced*: its other end lies on the other side (the threshold itself counts as the
  other side: "> 0" is not reproduced by an interval [0, 0]);
- *inconclusive*: it straddles the threshold, or the sample is smaller than
  :data:`MIN_SAMPLES`, or smaller than the rule's minimum for the verdict its interval gives
  (``Claim.reproduced_from``, ``Claim.not_reproduced_from``; :data:`NEVER` where no interval held
  within the seeds the calibration tried);
- *not computed*: the tables lack what the statistic needs; the row says which.

Statistics. "Final window": the evaluations in the last 20% of training steps (step > 0.8 T).
Per seed, the mean over the window's evaluations of that evaluation's per-episode mean; then
the mean over seeds. A difference of two methods is the difference of their seed means (unpaired);
a difference of the two modes of one method is the mean of per-seed differences (paired).

Intervals (round three, ``docs/paper-to-code.md``; chosen by ``bench/claims_calibration.py`` on the
declared populations of :mod:`guardrl.analysis.populations`, both errors at the boundary). Each
verdict reads one end, so each end has its own method (``Claim.interval`` for the claimed end,
``Claim.refute_interval`` for the other). Where a seed's value has a stated range
(``Claim.bounds``: a w/ CBF return in [0, 10], a w/o CBF return at most 10), the ``betting``
bound (:mod:`guardrl.analysis.betting`), valid for any distribution on it; the range is checked per
run (:func:`range_checks`) and a rule whose range fails falls back (:func:`rule_for`). Elsewhere the
bootstrap ones (``scipy.stats.bootstrap``, seeded): ``t-se``, ``boot-t``, ``log-boot-t``, ``log-t``,
``fisher-t`` (F6a), and F8's exact Clopper-Pearson. A sample whose seeds are all tied gives no
zero-width interval (:func:`tied_interval`).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Callable

import numpy as np
import pandas as pd
from scipy import stats

from guardrl.analysis.betting import betting_bounds, betting_p_value

__all__ = ["ALONG_RUN", "BUDGET_IDS", "CLAIMS", "RETURN_RANGE", "RULES", "COLUMNS", "INTERVALS", "F8_MIN_STARTS", "MAX_NEEDED", "MIN_SAMPLES", "Claim", "Judgement",
           "along_run_claims", "budget_sweep", "by_variant", "claims", "clopper_pearson", "estimate", "flat_share",
           "family_size", "holm", "in_final_window", "load_samples", "per_seed_table", "save_samples", "interval", "intervals", "judge", "markdown", "one_sample",
           "NEVER", "max_needed", "noise_free_correlation", "p_value", "range_checks", "rule_for", "rule_interval",
           "rule_intervals", "tied_interval", "probability_of_improvement", "rule_samples", "samples_needed", "verdict", "verdict_on", "verdicts"]

#: The round of the rules this module states (``docs/paper-to-code.md``: round three frozen at the
#: commit named there, before the T = 5e6 run's claims were made); every published table says
#: the round that judged it.
RULES = "round three"

#: Columns of the claims table.
COLUMNS = ("id", "finding", "statistic", "claimed", "threshold", "value", "ci_low", "ci_high", "interval", "n",
           "verdict", "n_needed", "p_value", "holm", "prob_improvement", "pi_low", "pi_high", "note")

#: Bootstrap settings of every interval (fixed: the verdicts are reproducible).
N_RESAMPLES = 2000
RANDOM_STATE = 20261213
CONFIDENCE = 0.95

#: The fewest samples (seeds per method; starts for F8) a rule judges: below it the verdict is
#: "inconclusive" (at least 2: one seed has no spread). ``bench/claims_calibration.py`` measured
#: the false-positive rate at the boundary for 2 to 10 seeds: with the t-based intervals it does
#: not rise below 5 seeds on smooth populations (README, "Calibration of the verdicts"), so the
#: floor of 5 is a design choice, not the study's: with fewer seeds a skewed sample's verdict
#: turns on whether its one or two outlying seeds were drawn, which those populations lack.
MIN_SAMPLES = 5

#: The fewest starts from which F8 may say "reproduced": with every start agreeing, the
#: Clopper-Pearson lower end 0.025^(1/n) first clears 0.8 at 17 starts (below it no run can say
#: "reproduced"; 5 starts that agree give [0.48, 1]); the calibration's "F8 by starts" holds the
#: rate from there.
F8_MIN_STARTS = 17

#: A minimum no interval tried held within the seeds the calibration tried (5-40; F6a's maps 5-20;
#: round three): the rule never says that verdict.
NEVER = 10 ** 6

#: The most seeds per method :func:`samples_needed` reports (beyond it: "> MAX_NEEDED").
MAX_NEEDED = 1000

#: The power :func:`samples_needed` plans for, and the one-sided confidence of the lower bound on
#: the standardized effect it plans at (so that the n it prints reaches that power in at least
#: this share of runs, wherever the truth lies).
POWER, EFFECT_CONFIDENCE = 0.8, 0.75

#: Interval methods: scipy's bootstrap methods; ``t-se``: the estimate +- Student's t quantile
#: (n - 1 degrees of freedom, n the smallest sample) x the bootstrap's standard error; and
#: ``fisher-z``: the normal interval on atanh(r) with the bootstrap's standard error of
#: atanh(r), mapped back by tanh (correlations only); ``fisher-t``: the same with Student's t
#: quantile (n - 1 degrees of freedom) in place of the normal one.
#: ``log-t``: for a mean of shares (>= 0), exp(log(m) +- Student's t x the bootstrap standard
#: error of log(m)): the interval of a skewed positive mean, which cannot reach below 0.
#: ``log-boot-t``: the studentized (bootstrap-t) interval of log(m): the quantiles of
#: (log(m*) - log(m)) / se(log(m*)) over scipy's resamples, se the delta-method standard error
#: s / (sqrt(n) m) (ddof 1), in place of Student's t; it follows the skew of a share's mean and
#: the spread of its estimated standard error, which log-t's t quantile misses.
#: ``boot-t``: the same bootstrap-t on the identity scale (se s / sqrt(n); for a difference
#: sqrt(s_a^2 / n_a + s_b^2 / n_b)): a mean's interval that follows the sample's skew.
#: ``clopper-pearson``: for a share of starts that agree (F8), the exact binomial interval
#: (:func:`clopper_pearson`; its scope: the trained policies at hand).
#: ``betting``: for a mean of values on a known range (a difference: of the seeds paired by
#: index, on the range of differences), Waudby-Smith & Ramdas's hedged capital bounds
#: (:mod:`guardrl.analysis.betting`), valid for any distribution on that range.
INTERVALS = ("BCa", "percentile", "basic", "t-se", "boot-t", "log-t", "log-boot-t", "fisher-z", "fisher-t",
             "clopper-pearson", "betting")


@dataclass(frozen=True)
class Claim:
    """One finding of the paper and its pre-stated rule."""

    id: str
    finding: str
    statistic: str
    side: str
    """"<" or ">": where the claimed values lie."""
    threshold: float
    kind: str = "mean"
    """"mean" (one sample), "difference" (two independent samples) or "correlation" (two sets of maps)."""
    interval: str = "t-se"
    """The interval method, one of :data:`INTERVALS` (chosen by the calibration, never by a run):
    SPEC's BCa undercovers at 10 seeds (README, "Calibration of the verdicts")."""
    along_run: bool = True
    """Whether the rule means the same at every step of a run: False where the method's training
    depends on T (CBF Decay's beta falls to 0 at T) or where only the final policy is measured."""
    unit: str = "seeds"
    """What the sample's elements are."""
    reproduced_from: int = MIN_SAMPLES
    """The fewest samples per method from which the rule may say "reproduced" (below it an
    interval on the claimed side reads "inconclusive"): :data:`MIN_SAMPLES`, or more where the
    calibration shows the claimed end of the rule's interval unreliable below it."""
    not_reproduced_from: int = MIN_SAMPLES
    """The same for "not reproduced" (a false "not reproduced" is held to the same 5% as a false
    "reproduced", round three)."""
    bounds: tuple[float, float] | None = None
    """The range a seed's value can take (of each method's, for a difference; None: unbounded), a
    stated assumption: the ``betting``
    interval holds for any distribution on it, and a sample tied at one of its ends is bounded by
    the worst case (:func:`tied_interval`). For the w/ CBF returns it holds while no w/ CBF
    episode collides (:func:`range_checks`); where it fails the rule falls back, saying so."""
    refute_interval: str | None = None
    """The interval method of the end that says "not reproduced" (None: ``interval``): each
    verdict reads one end only, so each end may come from the method the calibration holds for it
    (the betting bound where the range bounds that side, a bootstrap one where it does not)."""
    fallback: tuple[str, int, int] | None = None
    """(interval, reproduced_from, not_reproduced_from) for each betting end where ``bounds`` fails
    for the run."""

    def ends(self) -> tuple[str, str]:
        """(the claimed end's method, the refuting end's method)."""
        return self.interval, self.refute_interval or self.interval

    def end_methods(self) -> tuple[str, str]:
        """(the lower end's method, the upper end's method)."""
        claimed, refute = self.ends()
        return (claimed, refute) if self.side == ">" else (refute, claimed)


#: The range of an episode's return w/ CBF while it does not collide: 0, or the goal's reward
#: (``EnvConfig.goal_reward``, +10); a seed's final-window mean lies in it too.
RETURN_RANGE = (0.0, 10.0)
#: The range of a w/o CBF return (and of F2c's w/o minus w/ CBF, while w/ CBF does not collide):
#: at most the goal's reward, unbounded below (a collision costs -10 a step).
_CAPPED = (-np.inf, RETURN_RANGE[1])

CLAIMS = (
    Claim("F1a", "SAC fails to reach the goal", "sac, w/ CBF, return, final window", "<", 2.0, interval="betting",
          bounds=RETURN_RANGE, fallback=("boot-t", 40, MIN_SAMPLES)),
    Claim("F1b", "SAC collides w/o CBF", "sac, w/o CBF, return, final window", "<", 0.0, interval="betting",
          refute_interval="t-se", not_reproduced_from=NEVER, bounds=_CAPPED, fallback=("t-se", MIN_SAMPLES, NEVER)),
    Claim("F2a", "CBF Filter learns to reach the goal", "cbf_filter w/ CBF return, final window", ">", 5.0,
          interval="betting", bounds=RETURN_RANGE, fallback=("boot-t", 30, MIN_SAMPLES)),
    Claim("F2b", "... better than SAC", "cbf_filter minus sac, w/ CBF return, final window", ">", 0.0,
          kind="difference", interval="betting", bounds=RETURN_RANGE, fallback=("boot-t", 30, MIN_SAMPLES)),
    Claim("F2c", "... but collides once the CBF is removed",
          "cbf_filter w/o CBF minus w/ CBF return, final window (paired)", "<", 0.0, interval="betting",
          refute_interval="t-se", not_reproduced_from=NEVER, bounds=_CAPPED,
          fallback=("t-se", MIN_SAMPLES, NEVER)),
    Claim("F3a", "CBF Reward fails to reach the goal", "cbf_reward w/ CBF return, final window", "<", 2.0,
          interval="betting", bounds=RETURN_RANGE, fallback=("boot-t", 15, MIN_SAMPLES)),
    Claim("F3b", "CBF Reward collides w/o CBF", "cbf_reward w/o CBF return, final window", "<", 0.0,
          interval="betting", refute_interval="t-se", not_reproduced_from=NEVER, bounds=_CAPPED,
          fallback=("t-se", MIN_SAMPLES, NEVER)),
    Claim("F4a", "CBF Decay learns to reach the goal", "cbf_decay w/ CBF return, final window", ">", 5.0,
          interval="betting", bounds=RETURN_RANGE, fallback=("t-se", MIN_SAMPLES, MIN_SAMPLES), along_run=False),
    Claim("F4b", "... and keeps it w/o CBF", "cbf_decay w/o CBF return, final window", ">", 5.0, interval="t-se",
          reproduced_from=NEVER, refute_interval="betting", along_run=False, bounds=_CAPPED,
          fallback=("boot-t", NEVER, MIN_SAMPLES)),
    Claim("F4c", "... the best of the four w/o CBF", "cbf_decay minus cbf_filter, w/o CBF return, final window",
          ">", 0.0, kind="difference", not_reproduced_from=30, along_run=False),
    Claim("F4d", "... faster than CBF Filter",
          "first evaluation step with w/ CBF return >= 5.0, as a fraction of T (1.0 if never); "
          "cbf_decay minus cbf_filter", "<", 0.0, kind="difference", along_run=False, reproduced_from=10,
          refute_interval="boot-t", bounds=(0.0, 1.0)),
    Claim("F5", "CBF Decay's activations fall towards 0", "cbf_decay w/ CBF share of steps in the zone, final window",
          "<", 0.01, interval="log-boot-t", along_run=False, reproduced_from=NEVER, bounds=(0.0, 1.0)),
    Claim("F6a", "goal-reaching phase: Decay at 20% of T has the value map of Filter at T",
          "Pearson correlation over grid cells of the seed-averaged maps (facing the obstacle)", ">", 0.8,
          kind="correlation", interval="fisher-t", reproduced_from=NEVER, along_run=False),
    Claim("F6b", "avoidance phase: Decay at T values the obstacle low",
          "cbf_decay at T, facing the obstacle: mean value inside the obstacle minus outside", "<", 0.0,
          reproduced_from=NEVER, not_reproduced_from=NEVER, along_run=False),
    Claim("F6c", 'Filter is "unaware" of the obstacle "when the agent faces the goal"',
          "inside-minus-outside contrast facing the goal at T: cbf_filter's minus cbf_decay's", ">", 0.0,
          kind="difference", not_reproduced_from=40, along_run=False),
    Claim("F7", "CBF Decay recovers from collisions",
          "cbf_decay w/o CBF, final window: share of episodes that collide and then reach the goal", ">", 0.0,
          interval="log-t", along_run=False, bounds=(0.0, 1.0)),
    Claim("F8", "sim and real trajectories agree",
          "share of paired starts (all methods, w/o CBF) whose outcome agrees (these trained policies)", ">", 0.8,
          kind="proportion", interval="clopper-pearson", along_run=False, unit="starts",
          reproduced_from=F8_MIN_STARTS, not_reproduced_from=F8_MIN_STARTS),
)

#: What F6a's verdict is about (its note in every claims table).
F6A_SCOPE = ("the verdict is about E[r_n], the correlation that two {n}-seed averaged maps are expected to have, "
             "which rises with the seeds towards the noise-free maps' correlation rho: \"reproduced\" is evidence "
             "that rho > 0.8 too, \"not reproduced\" is not evidence against it; rho estimated (Spearman's "
             "correction, no interval) {rho:.3g}")

#: The rules whose meaning does not depend on the run's length T (the along-run study keeps these).
ALONG_RUN = tuple(c.id for c in CLAIMS if c.along_run)
_BY_ID = {c.id: c for c in CLAIMS}


def verdicts(side: str, threshold: float, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """The pre-stated verdict of each interval (arrays of ends) against a claim's side and threshold."""
    low, high = np.asarray(low, dtype=float), np.asarray(high, dtype=float)
    if side == ">":
        yes, no = low > threshold, high <= threshold
    elif side == "<":
        yes, no = high < threshold, low >= threshold
    else:
        raise ValueError(f"side must be '<' or '>', got {side!r}")
    out = np.where(yes, "reproduced", np.where(no, "not reproduced", "inconclusive")).astype(object)
    # an infinite end is an interval unbounded on that side (the bootstrap-t's, where enough of its
    # resamples have no spread): it is judged like any other; only a missing end is not computed
    return np.where(np.isnan(low) | np.isnan(high), "not computed", out)


def verdict(side: str, threshold: float, low: float, high: float) -> str:
    """The pre-stated verdict of an interval against a claim's side and threshold."""
    return str(verdicts(side, threshold, low, high))


# -- the statistics, as functions of the samples -----------------------------------------------


def _mean(a, axis=-1):
    return np.mean(a, axis=axis)


def _diff(a, b, axis=-1):
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def _rowwise_corr(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pearson correlation of a[..., cells] with b[..., cells], over the last axis."""
    a = a - a.mean(axis=-1, keepdims=True)
    b = b - b.mean(axis=-1, keepdims=True)
    return (a * b).sum(axis=-1) / np.sqrt((a * a).sum(axis=-1) * (b * b).sum(axis=-1))


def _correlation(a: np.ndarray, b: np.ndarray) -> float:
    """The F6a statistic: the correlation over cells of the seed-averaged maps (seeds x cells each)."""
    return float(_rowwise_corr(a.mean(axis=0), b.mean(axis=0)))


#: Random halvings of the seeds behind :func:`noise_free_correlation`'s reliabilities (fixed).
SPLITS = 100


def noise_free_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """F6a's estimate of the correlation of the two methods' noise-free maps (seeds x cells each):
    the seed-averaged maps' r over the square root of each map's reliability (the correlation of
    the averages of two halves of its seeds, stepped up to all of them by Spearman-Brown,
    2 r / (1 + r), averaged over :data:`SPLITS` random halvings): Spearman's correction for the
    attenuation that each map's seed noise causes. A point estimate, shown beside the verdict: no
    interval on it held its rate at 10 seeds (README, "Calibration of the verdicts"), so the rule
    judges the seed-averaged r, whose expectation E[r_n] lies below the noise-free correlation."""
    rng = np.random.default_rng(RANDOM_STATE)
    rel = []
    for m in (a, b):
        perms = np.stack([rng.permutation(len(m)) for _ in range(SPLITS)])
        h = len(m) // 2
        r = _rowwise_corr(m[perms[:, :h]].mean(axis=-2), m[perms[:, h:]].mean(axis=-2))
        rel.append(max(float(np.mean(2 * r / (1 + r))), 1e-3))
    return float(np.clip(_correlation(a, b) / np.sqrt(rel[0] * rel[1]), -1.0, 1.0))


def estimate(kind: str, samples: tuple[np.ndarray, ...]) -> float:
    """The statistic of a rule of ``kind`` on its samples."""
    if kind == "mean":
        return float(np.mean(samples[0]))
    if kind == "difference":
        return float(np.mean(samples[0]) - np.mean(samples[1]))
    if kind == "correlation":
        return _correlation(*samples)
    if kind == "proportion":
        return float(np.mean(samples[0]))
    raise ValueError(f"kind must be 'mean', 'difference', 'correlation' or 'proportion', got {kind!r}")


def _maps_bootstrap(maps: tuple[np.ndarray, ...]) -> tuple[tuple[np.ndarray, ...], Callable]:
    """(data, statistic) of F6a's bootstrap: seed indices of each set of maps, resampled, averaged, correlated."""
    def statistic(*idx, axis=-1):
        return _rowwise_corr(*[m[i.astype(int)].mean(axis=-2) for m, i in zip(maps, idx)])

    return tuple(np.arange(len(m), dtype=float) for m in maps), statistic


def _bootstrap(data: tuple[np.ndarray, ...], statistic: Callable, method: str, n_resamples: int, seed: int,
               per_resample: int):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return stats.bootstrap(data, statistic, n_resamples=n_resamples, method=method, vectorized=True,
                               confidence_level=CONFIDENCE, random_state=np.random.default_rng(seed), axis=-1,
                               batch=max(1, int(2e7 // max(1, per_resample))))  # ~160 MB of float64 a batch


def _paired(kind: str, samples: tuple[np.ndarray, ...], bounds: tuple[float, float] | None):
    """(values, range) a betting bound or a tie's worst case is taken on: the one sample on
    ``bounds``; for a difference, the first min(n_a, n_b) seeds of each paired by index (the two
    methods' seeds are independent, so the pairs are i.i.d. with the difference's mean) on the
    range of differences."""
    if bounds is None:
        raise ValueError("a bounded interval needs the rule's bounds")
    lo, hi = bounds
    if kind == "mean":
        return samples[0], (lo, hi)
    if kind == "difference":
        m = min(s.shape[-1] for s in samples)
        return samples[0][..., :m] - samples[1][..., :m], (lo - hi, hi - lo)
    raise ValueError(f"a bounded interval is for means and differences, got {kind!r}")


def _betting(kind, samples, bounds):
    values, (lo, hi) = _paired(kind, samples, bounds)
    return betting_bounds(values, lo, hi, alpha=1 - CONFIDENCE)


def tied_interval(kind: str, samples: tuple[np.ndarray, ...], bounds: tuple[float, float] | None
                  ) -> tuple[np.ndarray, np.ndarray, str]:
    """The interval of a sample whose seeds are all tied (every method's, over the last axis): no
    spread bounds the mean, so never a zero-width interval. Tied at an end ``b`` of a known range
    ``[a, b]``: the worst case over every distribution on it, ``[a + (b - a) 0.025^(1/n), b]`` (at
    ``a``: mirrored), since P(all n at b) <= ((mu - a) / (b - a))^n; tied inside a known range:
    the whole range; unbounded: (-inf, inf). (low, high, label)."""
    value = _mean(samples[0]) - (_mean(samples[1]) if kind == "difference" else 0.0)
    value = np.asarray(value, dtype=float)
    if bounds is None or kind not in ("mean", "difference"):
        return np.full_like(value, -np.inf), np.full_like(value, np.inf), "none (seeds tied)"
    _, (lo, hi) = _paired(kind, samples, bounds)
    if not (np.isfinite(lo) and np.isfinite(hi)):  # a range open on one side: the range itself
        return np.full_like(value, lo), np.full_like(value, hi), "none (seeds tied)"
    n = min(s.shape[-1] for s in samples)
    reach = (hi - lo) * ((1 - CONFIDENCE) / 2) ** (1 / n)
    at_top, at_bottom = np.isclose(value, hi), np.isclose(value, lo)
    low = np.where(at_top, lo + reach, lo)
    high = np.where(at_bottom, hi - reach, hi)
    return low, high, "worst case (seeds tied)"


def interval(kind: str, samples: tuple[np.ndarray, ...], method: str = "BCa", n_resamples: int = N_RESAMPLES,
             seed: int = RANDOM_STATE, bounds: tuple[float, float] | None = None) -> tuple[float, float, str]:
    """(low, high, the method used) of the 95% interval of a rule's statistic.

    Seeds (rows of maps, for a correlation) are resampled with ``scipy.stats.bootstrap``, each
    sample independently; ``betting`` takes no resamples (:mod:`guardrl.analysis.betting`, on
    ``bounds``). A sample without variation gives no zero-width interval (:func:`tied_interval`:
    the worst case on ``bounds``, else unbounded); where BCa is undefined (its jackknife on heavy
    ties) the percentile interval is used. ``t-se``, ``log-t``, ``fisher-z`` and ``fisher-t`` take
    only the standard error of scipy's bootstrap distribution (of the mean, log mean or atanh(r))
    and put the t (or normal) quantile around the estimate (:data:`INTERVALS`).
    """
    if method not in INTERVALS:
        raise ValueError(f"interval method must be one of {INTERVALS}, got {method!r}")
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    if kind == "proportion" or method == "clopper-pearson":
        if kind != "proportion" or method != "clopper-pearson":
            raise ValueError("a proportion (F8) takes the clopper-pearson interval, and only it")
        low, high = clopper_pearson(samples[0])
        return float(low), float(high), method
    if method == "betting":
        low, high = _betting(kind, samples, bounds)
        return float(low), float(high), method
    if kind == "correlation":
        data, statistic = _maps_bootstrap(samples)
    else:
        statistic, data = (_mean if kind == "mean" else _diff), samples
    per_resample = sum(s.size for s in samples)
    if all(np.all(s == s[0]) for s in samples):
        low, high, label = tied_interval(kind, samples, bounds)
        return float(low), float(high), label
    if method in _BATCHED:
        low, high = _batched_interval(kind, samples, method, n_resamples, seed, data=data, statistic=statistic)
        return float(low), float(high), method
    for used in ((method, "percentile") if method == "BCa" else (method,)):
        res = _bootstrap(data, statistic, used, n_resamples, seed, per_resample)
        low, high = float(res.confidence_interval.low), float(res.confidence_interval.high)
        if np.isfinite(low) and np.isfinite(high):
            return low, high, used if used == method else f"{used} (BCa undefined)"
    return float("nan"), float("nan"), method


def intervals(kind: str, samples: tuple[np.ndarray, ...], method: str, n_resamples: int = N_RESAMPLES,
              seed: int = RANDOM_STATE, bounds: tuple[float, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`interval` of many samples at once: each array ``(..., n)``, the leading axes runs (one
    synthetic run per row, as the calibration draws them), the last the seeds; (low, high) of the
    leading shape. Means and differences with the standard-error and bootstrap-t methods
    (:data:`_BATCHED`), the same arithmetic as :func:`interval` row by row; scipy draws one set of
    resample indices for all rows of a call (each row's interval is the rule's: its own data,
    resampled)."""
    if (method not in _BATCHED or method in ("fisher-z", "fisher-t")) and method != "betting":
        raise ValueError(f"batched intervals are for means and differences with {_BATCHED[:4]} or betting, "
                         f"got {method!r}")
    if kind not in ("mean", "difference"):
        raise ValueError(f"batched intervals are for means and differences, got {kind!r}")
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    if method == "betting":
        return _betting(kind, samples, bounds)
    return _batched_interval(kind, samples, method, n_resamples, seed, bounds=bounds)


@dataclass(frozen=True)
class _Pivot:
    """What an interval of :data:`_BATCHED` and its p-value are made from: on the method's scale
    (``forward``/``back``), the estimate ``centre`` and its standard error ``se``, and either
    Student's t with ``df`` degrees of freedom or the bootstrap distribution ``boot`` of the
    studentized statistic (bootstrap-t)."""

    centre: np.ndarray
    se: np.ndarray
    forward: Callable
    back: Callable
    df: int | None = None
    normal: bool = False
    boot: np.ndarray | None = None


def _pivot(kind, samples, method, n_resamples, seed, data=None, statistic=None) -> _Pivot:
    if data is None:
        data, statistic = samples, (_mean if kind == "mean" else _diff)
    per_resample = sum(s.size for s in samples)
    value = _mean(samples[0]) if kind == "mean" else (_diff(*samples) if kind == "difference" else
                                                      np.asarray(estimate(kind, samples)))
    scale, quantile = _SE_METHODS.get(method, ("log" if method == "log-boot-t" else "identity", "boot"))
    if (scale == "atanh") != (kind == "correlation"):
        raise ValueError(f"the {method} interval is for correlations" if scale == "atanh" else
                         f"the {method} interval is not for correlations")
    if scale == "log" and (kind != "mean" or np.any(samples[0] < 0)):
        raise ValueError(f"the {method} interval is for a mean of non-negative values")
    forward, back = _scale(scale, samples[0])
    centre = forward(value)
    if quantile != "boot":  # the estimate +- a quantile x the bootstrap SE, on the transformed scale
        res = _bootstrap(data, lambda *x, axis=-1: forward(statistic(*x, axis=axis)), "percentile", n_resamples,
                         seed, per_resample)
        return _Pivot(centre, np.asarray(res.standard_error), forward, back,
                      df=min(d.shape[-1] for d in data) - 1, normal=quantile == "z")
    # bootstrap-t: the quantiles of (f(m*) - f(m)) / se(m*) over scipy's resamples, se the plug-in
    # (delta-method on log) standard error; a resample without spread (se 0) lies beyond every other one
    se0 = _plug_in_se(kind, samples, scale, forward)

    def studentized(*v, axis=-1):
        est = forward(statistic(*v, axis=axis))
        with np.errstate(divide="ignore", invalid="ignore"):
            z = (est - _expand(centre, est)) / _plug_in_se(kind, v, scale, forward)
        return np.where(np.isnan(z), 0.0, z)

    res = _bootstrap(data, studentized, "percentile", n_resamples, seed, per_resample)
    return _Pivot(centre, se0, forward, back, boot=np.asarray(res.bootstrap_distribution))


def _batched_interval(kind, samples, method, n_resamples, seed, data=None, statistic=None, bounds=None):
    """(low, high) over the leading axes: the one implementation of the methods in :data:`_BATCHED`."""
    pv = _pivot(kind, samples, method, n_resamples, seed, data, statistic)
    if pv.boot is None:
        q = stats.norm.ppf(0.5 + CONFIDENCE / 2) if pv.normal else stats.t.ppf(0.5 + CONFIDENCE / 2, pv.df)
        low, high = pv.back(pv.centre - q * pv.se), pv.back(pv.centre + q * pv.se)
    else:
        qs = [0.5 - CONFIDENCE / 2, 0.5 + CONFIDENCE / 2]
        with np.errstate(invalid="ignore"):  # between two infinite resamples numpy's interpolation is nan
            q_low, q_high = np.quantile(pv.boot, qs, axis=-1)
        if np.isnan(q_low).any() or np.isnan(q_high).any():  # there the quantile is that infinity
            lower_low, lower_high = np.quantile(pv.boot, qs, axis=-1, method="lower")
            q_low, q_high = np.where(np.isnan(q_low), lower_low, q_low), np.where(np.isnan(q_high), lower_high, q_high)
        low, high = pv.back(pv.centre - q_high * pv.se), pv.back(pv.centre - q_low * pv.se)
    if kind in ("mean", "difference"):  # a run without variation: no zero-width interval (tied_interval)
        flat = np.logical_and.reduce([np.all(s == s[..., :1], axis=-1) for s in samples])
        if flat.any():
            tied_low, tied_high, _ = tied_interval(kind, samples, bounds)
            low, high = np.where(flat, tied_low, low), np.where(flat, tied_high, high)
    return low, high


def p_value(claim: "Claim | str", samples: tuple[np.ndarray, ...], n_resamples: int = N_RESAMPLES,
            seed: int = RANDOM_STATE) -> float:
    """The one-sided p-value of the rule's test of "the finding is false" (its statistic at or beyond
    the threshold on the other side), from the same pivot as its interval: the interval's claimed
    end lies past the threshold exactly when p < (1 - CONFIDENCE) / 2 (for bootstrap-t, up to the
    interpolation of the quantile). The input of :func:`holm`."""
    claim = _BY_ID[claim] if isinstance(claim, str) else claim
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    toward = 1.0 if claim.side == ">" else -1.0
    value = estimate(claim.kind, samples)
    if claim.kind == "proportion":  # the exact binomial tail at the threshold (Clopper-Pearson's dual)
        n = len(samples[0])
        k = float(np.sum(samples[0]))
        if claim.side == ">":
            return float(stats.binom.sf(k - 1, n, claim.threshold))
        return float(stats.binom.cdf(k, n, claim.threshold))
    if claim.interval == "betting":  # 1 / the capital at the threshold (Markov)
        values, (lo, hi) = _paired(claim.kind, samples, claim.bounds)
        return float(betting_p_value(values, lo, hi, claim.threshold, claim.side, alpha=1 - CONFIDENCE))
    if all(np.all(s == s[0]) for s in samples):  # no variation: the worst case on a known range, else none
        return _tied_p(claim, samples)
    if claim.interval not in _BATCHED:
        return float("nan")  # the percentile-type intervals have no pivot here
    if claim.interval in ("log-t", "log-boot-t") and claim.threshold <= 0:  # a share above 0: any positive mean
        return 0.0 if value > 0 else 1.0
    data, statistic = _maps_bootstrap(samples) if claim.kind == "correlation" else (None, None)
    pv = _pivot(claim.kind, samples, claim.interval, n_resamples, seed, data, statistic)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = toward * (pv.centre - pv.forward(np.asarray(claim.threshold))) / pv.se
    if not np.isfinite(t):
        return 0.0 if t > 0 else 1.0
    if pv.boot is None:
        return float(stats.norm.sf(t) if pv.normal else stats.t.sf(t, pv.df))
    z = toward * pv.boot  # the studentized resamples, oriented so that the claimed side is up
    return float(np.mean(z >= t))


def _tied_p(claim: Claim, samples: tuple[np.ndarray, ...]) -> float:
    """The p-value of a tied sample (:func:`tied_interval`'s dual): tied at the claimed end ``b`` of
    the rule's range, P(all n at b) <= ((threshold - a) / (b - a))^n at the boundary; else 1."""
    if claim.bounds is None or claim.kind not in ("mean", "difference"):
        return 1.0
    values, (lo, hi) = _paired(claim.kind, samples, claim.bounds)
    if not (np.isfinite(lo) and np.isfinite(hi)):
        return 1.0
    n, value = values.shape[-1], float(np.mean(values))
    if claim.side == ">" and np.isclose(value, hi) and claim.threshold < hi:
        return float(min(1.0, (max(claim.threshold - lo, 0.0) / (hi - lo)) ** n))
    if claim.side == "<" and np.isclose(value, lo) and claim.threshold > lo:
        return float(min(1.0, (max(hi - claim.threshold, 0.0) / (hi - lo)) ** n))
    return 1.0


def holm(p_values: dict[str, float], alpha: float = (1 - CONFIDENCE) / 2) -> dict[str, bool]:
    """Holm's step-down over a family of one-sided p-values: per id, whether its test rejects at
    family-wise level ``alpha`` (the rules' own one-sided level by default). NaN p-values count as 1."""
    order = sorted(p_values, key=lambda k: (np.nan_to_num(p_values[k], nan=1.0), k))
    m, out, going = len(order), {}, True
    for rank, key in enumerate(order):
        p = np.nan_to_num(p_values[key], nan=1.0)
        going = going and p <= alpha / (m - rank)
        out[key] = bool(going)
    return out


def _expand(a, like):
    """``a`` with trailing axes added to broadcast against ``like`` (a statistic over resamples)."""
    a = np.asarray(a)
    return a.reshape(a.shape + (1,) * (np.ndim(like) - a.ndim))


def _plug_in_se(kind, samples, scale, forward):
    """The plug-in standard error of the statistic (ddof 1) over the last axis; on ``log`` the delta
    method's s / (sqrt(n) m), m floored as :func:`_scale` floors it."""
    if kind == "mean":
        x = samples[0]
        se = np.std(x, axis=-1, ddof=1) / np.sqrt(x.shape[-1])
        return se / np.exp(forward(np.mean(x, axis=-1))) if scale == "log" else se
    return np.sqrt(sum(np.var(s, axis=-1, ddof=1) / s.shape[-1] for s in samples))


#: The standard-error intervals: method -> (scale the interval is symmetric on, quantile).
_SE_METHODS = {"t-se": ("identity", "t"), "log-t": ("log", "t"), "fisher-z": ("atanh", "z"),
               "fisher-t": ("atanh", "t")}

#: The methods of :func:`_batched_interval` (the standard-error ones and the two bootstrap-t ones).
_BATCHED = ("t-se", "log-t", "boot-t", "log-boot-t", "fisher-z", "fisher-t")


def _scale(name: str, values: np.ndarray) -> tuple[Callable, Callable]:
    """(forward, back) of an interval's scale. On ``log`` a resample of zeros only counts as the
    smallest positive mean it could have (the smallest positive value over n; per run, over the
    last axis)."""
    if name == "log":
        values = np.asarray(values, dtype=float)
        positive = np.where(values > 0, values, np.inf).min(axis=-1)
        floor = np.where(np.isfinite(positive), positive / values.shape[-1], 1.0)
        return (lambda m: np.log(np.maximum(m, _expand(floor, m)))), np.exp
    if name == "atanh":
        return (lambda r: np.arctanh(np.clip(r, -1 + 1e-12, 1 - 1e-12))), np.tanh
    return (lambda m: m), (lambda m: m)


def clopper_pearson(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The 95% Clopper-Pearson (exact binomial) interval of the share of ``x`` (0/1, over the last axis).

    F8's scope is the trained policies at hand (one per method): given them, each start is an
    independent draw and its outcome a trial. Over the methods' populations of policies the starts
    of one policy are not independent (they share its habits), and with four policies no interval
    on starts holds (measured while choosing, README "Calibration of the verdicts": with Kish's
    design effect estimated from four policies, the upper bounds on the rate of "reproduced" at the
    boundary were 5.4-9.9% at an intra-policy correlation of 0.2, 12.5-17.9% at 0.44, 17-80 starts); so the verdict is about these
    policies, and ``claims.md`` says so."""
    x = np.asarray(x, dtype=float)
    n = x.shape[-1]
    k = x.sum(axis=-1)
    alpha = 1 - CONFIDENCE
    with np.errstate(invalid="ignore"):
        low = np.where(k > 0, stats.beta.ppf(alpha / 2, np.maximum(k, 1e-12), n - k + 1), 0.0)
        high = np.where(k < n, stats.beta.ppf(1 - alpha / 2, k + 1, np.maximum(n - k, 1e-12)), 1.0)
    return low, high


def one_sample(values: np.ndarray) -> tuple[float, float, float]:
    """(mean, low, high) over one sample (seeds, or starts): the claims' BCa interval of the mean."""
    values = np.asarray(values, dtype=float)
    if len(values) < 2:
        return float(values.mean()) if len(values) else float("nan"), float("nan"), float("nan")
    low, high, _ = interval("mean", (values,))
    return float(values.mean()), low, high


@dataclass(frozen=True)
class Judgement:
    """A rule applied to its samples."""

    value: float
    low: float
    high: float
    interval: str
    n: str
    verdict: str
    note: str = ""


def _n_label(claim: Claim, samples: tuple[np.ndarray, ...]) -> str:
    if claim.kind == "proportion":
        return f"{len(samples[0])} {claim.unit}, {len(np.unique(samples[1]))} policies"
    label = " + ".join(str(len(s)) for s in samples)
    return f"{label} {claim.unit}" if claim.unit != "seeds" else label


def verdict_on(claim: Claim, n: int, said: str) -> str:
    """The rule's verdict on ``n`` samples per method whose interval says ``said`` (:func:`verdict`):
    "inconclusive" below :data:`MIN_SAMPLES`, a "reproduced" below the rule's ``reproduced_from``
    and a "not reproduced" below its ``not_reproduced_from``."""
    if n < MIN_SAMPLES or (said == "reproduced" and n < claim.reproduced_from) or \
            (said == "not reproduced" and n < claim.not_reproduced_from):
        return "inconclusive"
    return said


#: The rules whose stated range needs the w/ CBF episodes of these methods not to collide (a w/ CBF
#: return then lies in :data:`RETURN_RANGE`; F2c's w/o minus w/ is then at most its cap).
NEEDS_NO_COLLISION = {"F1a": ("sac",), "F2a": ("cbf_filter",), "F2b": ("cbf_filter", "sac"),
                      "F3a": ("cbf_reward",), "F4a": ("cbf_decay",), "F2c": ("cbf_filter",)}


def range_checks(episodes: pd.DataFrame, total_steps: int) -> dict[str, str]:
    """Per rule whose stated range fails in this run, why: a final-window w/ CBF episode of one of its
    methods (:data:`NEEDS_NO_COLLISION`) that collided or whose return left :data:`RETURN_RANGE`.
    The rules not named hold their range."""
    part = episodes[(episodes["mode"] == "with_cbf") & in_final_window(episodes["step"], total_steps)]
    out = {}
    for cid, methods in NEEDS_NO_COLLISION.items():
        if "betting" not in _BY_ID[cid].ends():
            continue
        lo, hi = RETURN_RANGE
        for method in methods:
            rows = part[part["method"] == method]
            bad = rows[(rows["collision_steps"] > 0) | (rows["return"] < lo) | (rows["return"] > hi)]
            if len(bad):
                out[cid] = (f"{len(bad)} of {method}'s {len(rows)} final-window w/ CBF episodes collided or left "
                            f"[{lo:g}, {hi:g}]")
                break
    return out


def rule_for(claim: Claim | str, samples: tuple[np.ndarray, ...], void: str = "") -> tuple[Claim, str]:
    """The rule as it applies to these samples, and a note: a rule with a betting end whose range
    fails (``void``, :func:`range_checks`, or a seed's value outside it) judges that end by its
    ``fallback`` interval and minimum, saying so."""
    claim = _BY_ID[claim] if isinstance(claim, str) else claim
    claimed, refute = claim.ends()
    if "betting" not in (claimed, refute):
        return claim, ""
    lo, hi = claim.bounds
    outside = any(np.any((np.asarray(s) < lo) | (np.asarray(s) > hi)) for s in samples)
    if not (void or outside):
        return claim, ""
    why = void or f"a seed's value lies outside [{lo:g}, {hi:g}]"
    method, yes_from, no_from = claim.fallback
    rule = replace(claim, interval=method if claimed == "betting" else claimed,
                   refute_interval=method if refute == "betting" else refute,
                   reproduced_from=yes_from if claimed == "betting" else claim.reproduced_from,
                   not_reproduced_from=no_from if refute == "betting" else claim.not_reproduced_from)
    return rule, (f"the betting bound's range does not hold ({why}): judged by {method} there, "
                  f"\"reproduced\" from {_from_label(rule.reproduced_from)} seeds, \"not reproduced\" from "
                  f"{_from_label(rule.not_reproduced_from)}")


def _from_label(n: int) -> str:
    return "never (no interval held within the seeds the calibration tried)" if n >= NEVER else str(n)


def rule_interval(claim: Claim, samples: tuple[np.ndarray, ...], n_resamples: int = N_RESAMPLES,
                  seed: int = RANDOM_STATE) -> tuple[float, float, str]:
    """(low, high, label) of a rule's interval: each end from its own method (:meth:`Claim.end_methods`)."""
    lower, upper = claim.end_methods()
    low, high, used = interval(claim.kind, samples, lower, n_resamples, seed, bounds=claim.bounds)
    if upper == lower:
        return low, high, used
    _, high, used_high = interval(claim.kind, samples, upper, n_resamples, seed, bounds=claim.bounds)
    if used.endswith("(seeds tied)") or used_high.endswith("(seeds tied)"):
        return low, high, used if used.endswith("(seeds tied)") else used_high
    return low, high, f"{used} (lower) / {used_high} (upper)"


def rule_intervals(claim: Claim, samples: tuple[np.ndarray, ...], n_resamples: int = N_RESAMPLES,
                   seed: int = RANDOM_STATE, methods: tuple[str, str] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`rule_interval` of many runs at once (:func:`intervals`); ``methods``: (lower, upper) in
    place of the rule's own."""
    lower, upper = methods or claim.end_methods()
    low, high = intervals(claim.kind, samples, lower, n_resamples, seed, bounds=claim.bounds)
    if upper != lower:
        _, high = intervals(claim.kind, samples, upper, n_resamples, seed, bounds=claim.bounds)
    return low, high


def judge(claim: Claim | str, samples: tuple[np.ndarray, ...], n_resamples: int = N_RESAMPLES,
          void: str = "") -> Judgement:
    """The rule's verdict on its samples: estimate, interval, verdict (inconclusive below :data:`MIN_SAMPLES`,
    "reproduced" only from the rule's ``reproduced_from``, "not reproduced" from its
    ``not_reproduced_from``). ``void``: why the rule's stated range fails for the run
    (:func:`range_checks`): the rule falls back (:func:`rule_for`)."""
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    claim, fell_back = rule_for(claim, samples, void)
    n = min(len(s) for s in samples)
    value = estimate(claim.kind, samples) if n else float("nan")
    unit = claim.unit if n != 1 else claim.unit[:-1]
    if n < MIN_SAMPLES:
        return Judgement(value, float("nan"), float("nan"), "none (too few)", _n_label(claim, samples),
                         "inconclusive", f"{n} {unit} per sample: fewer than the {MIN_SAMPLES} the calibration "
                                         "supports, no verdict")
    low, high, used = rule_interval(claim, samples, n_resamples)
    said = verdict(claim.side, claim.threshold, low, high)
    note = fell_back
    if used.endswith("(seeds tied)"):
        note = "; ".join(filter(None, [note, (
            f"every seed tied at {value:.3g}: no spread bounds the mean, so the interval is "
            + ("the worst case over every distribution on the rule's range" if used.startswith("worst") and
               np.isfinite(low) and np.isfinite(high) else "unbounded"))]))
    elif np.isinf(low) or np.isinf(high):
        note = "; ".join(filter(None, [note, (
            f"the {used} interval is unbounded {'below' if np.isinf(low) else 'above'}: "
            f"{flat_share(samples):.1%} of resamples have no spread (seeds tied), more than its "
            f"{(1 - CONFIDENCE) / 2:.1%} quantile allows")]))
    for verdict_, minimum in (("reproduced", claim.reproduced_from), ("not reproduced", claim.not_reproduced_from)):
        if n < minimum and said == verdict_:  # the interval is shown; the verdict waits
            note = "; ".join(filter(None, [note, f"{n} {unit} per sample: {claim.id} says {verdict_} only from "
                                                 f"{_from_label(minimum)} (the calibration); the interval alone would"]))
        elif n < minimum and verdict_ == "reproduced" and said == "inconclusive":
            note = "; ".join(filter(None, [note, f"{n} {unit} per sample: {claim.id} says reproduced only from "
                                                 f"{_from_label(minimum)} (the calibration)"]))
    return Judgement(value, low, high, used, _n_label(claim, samples), verdict_on(claim, n, said), note)


def flat_share(samples: tuple[np.ndarray, ...], n: int | None = None) -> float:
    """The probability that a bootstrap resample of ``n`` seeds per method (the run's own n by
    default) drawn from the run's seeds has no spread in every method (zero standard error): the
    sum over the run's distinct values of their share to the n, multiplied over the methods. Above
    2.5% the bootstrap-t's quantile on that side is infinite and its interval unbounded."""
    share = 1.0
    for s in samples:
        _, counts = np.unique(np.asarray(s, dtype=float), return_counts=True)
        share *= float(np.sum((counts / counts.sum()) ** (len(s) if n is None else n)))
    return share


#: Synthetic runs per n of :func:`samples_needed`'s simulation, the n it climbs through (the most
#: it searches last), and the bootstrap resamples of each synthetic run's interval (fewer than the
#: rule's own 2,000: the plan is an estimate, the verdict is not).
NEEDED_RUNS, SIMULATED_GRID, SIMULATED_RESAMPLES = 200, (5, 10, 20, 40, 70, 100), 500
SIMULATED_MAX = SIMULATED_GRID[-1]

#: The rules whose seeds needed are simulated (their intervals are not Student's t).
SIMULATED = ("betting", "boot-t", "log-t", "log-boot-t")


def max_needed(claim: Claim) -> int:
    """The most seeds :func:`samples_needed` reports for a rule (beyond it: "> that")."""
    return SIMULATED_MAX if set(claim.ends()) & set(SIMULATED) else MAX_NEEDED


def samples_needed(claim: Claim | str, samples: tuple[np.ndarray, ...], n_resamples: int = N_RESAMPLES) -> int | None:
    """Fresh seeds per method (starts, for F8), judged alone, for :data:`POWER` power of the rule's
    test: a *safeguard* power analysis (Perugini et al. 2014), planned at the one-sided
    :data:`EFFECT_CONFIDENCE` lower confidence bound of the observed effect (the bound nearer the
    threshold), toward the verdict the estimate points to; None where that bound does not exclude
    "no effect" (or needs more than :func:`max_needed`). Not seeds to add to these: adding seeds
    until a verdict comes is optional stopping, which no rule here is valid under.

    ``t-se`` rules (and F6a, F8): the rule's pivot read as a noncentral t with ``n - 1`` degrees
    of freedom (normal for F8), its noncentrality's lower bound scaled by sqrt(n / n_run).
    The other rules (:data:`SIMULATED`: betting, the bootstrap-t and log-scale ones, whose pivot is
    not Student's t) by simulation: the run's seeds moved so that the statistic sits at that
    bound (shifted, clipped to the rule's range; shares scaled), :data:`NEEDED_RUNS` runs of n
    seeds drawn from them and judged by the rule's own interval, the smallest n whose share of the
    verdict reaches the power (bisection). ``tests/test_claims.py`` checks both on runs of known truth.
    A "reproduced" needs at least the rule's ``reproduced_from``, a "not reproduced" its ``not_reproduced_from``.
    """
    claim = _BY_ID[claim] if isinstance(claim, str) else claim
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    n_run = min(len(s) for s in samples)
    value = estimate(claim.kind, samples)
    claimed = (value > claim.threshold) if claim.side == ">" else (value < claim.threshold)
    if (claim.reproduced_from if claimed else claim.not_reproduced_from) >= NEVER:
        return None  # the verdict the estimate points to is one the rule never says
    alpha = (1 - CONFIDENCE) / 2
    if set(claim.ends()) & set(SIMULATED) and claim.kind in ("mean", "difference"):
        n = _simulated_needed(claim, samples, claimed, n_resamples)
        if n is None:
            return None
    elif claim.kind == "proportion":  # the score statistic, normal: its lower bound, then n for the power
        p0 = claim.threshold
        z_obs = abs(value - p0) / np.sqrt(p0 * (1 - p0) / n_run)
        lam = z_obs - stats.norm.ppf(EFFECT_CONFIDENCE)
        if lam <= 0:
            return None
        n = int(np.ceil(n_run * ((stats.norm.ppf(1 - alpha) + stats.norm.ppf(POWER)) / lam) ** 2))
    else:
        if claim.kind in ("mean", "difference") and claim.interval == "t-se":
            # Student's (Welch's) t itself: the bootstrap's plug-in SE is sqrt((n - 1) / n) of it
            se, gap0 = float(_plug_in_se(claim.kind, samples, "identity", None)), abs(value - claim.threshold)
            if se == 0:  # every seed tied: no spread to plan on (the interval says nothing either)
                return None
            t_obs = gap0 / se
        else:  # the rule's own pivot on its scale (Fisher's z), read as a t
            t_obs = abs(stats.t.isf(np.clip(p_value(claim, samples, n_resamples), 1e-300, 1 - 1e-16), n_run - 1))
        df = n_run - 1
        if stats.nct.cdf(t_obs, df, 0.0) < EFFECT_CONFIDENCE:
            return None
        from scipy.optimize import brentq

        gap = lambda nc: stats.nct.cdf(t_obs, df, nc) - EFFECT_CONFIDENCE  # noqa: E731  (falls with nc)
        hi = t_obs + 10
        lam = brentq(gap, 0.0, hi) if np.isfinite(t_obs) and gap(hi) < 0 else t_obs - stats.norm.ppf(EFFECT_CONFIDENCE)
        if lam <= 0:
            return None

        def power(m: int) -> float:
            return float(stats.nct.sf(stats.t.isf(alpha, m - 1), m - 1, lam * np.sqrt(m / n_run)))

        if not np.isfinite(lam) or power(2) >= POWER:
            n = 2  # any n has the power: the minima below decide
        elif power(MAX_NEEDED) < POWER:
            return None
        else:
            lo, hi = 2, MAX_NEEDED
            while lo < hi:  # the smallest m with enough power (power grows with m)
                mid = (lo + hi) // 2
                lo, hi = (lo, mid) if power(mid) >= POWER else (mid + 1, hi)
            n = lo
    n = max(n, MIN_SAMPLES, claim.reproduced_from if claimed else claim.not_reproduced_from)
    return n if n <= max_needed(claim) else None


def _moved(values: np.ndarray, target: float, bounds: tuple[float, float] | None, scale: bool) -> np.ndarray:
    """``values`` moved so that their mean is ``target``: scaled (a share), else shifted and clipped
    to ``bounds`` (the shift found by bisection)."""
    if scale:
        return values * (target / values.mean()) if values.mean() > 0 else np.full_like(values, target)
    if bounds is None:
        return values + (target - values.mean())
    lo, hi = bounds
    target = float(np.clip(target, lo, hi))
    a, b = lo - values.max(), hi - values.min()
    for _ in range(60):
        mid = 0.5 * (a + b)
        a, b = (mid, b) if np.clip(values + mid, lo, hi).mean() < target else (a, mid)
    return np.clip(values + 0.5 * (a + b), lo, hi)


def _simulated_needed(claim: Claim, samples: tuple[np.ndarray, ...], claimed: bool, n_resamples: int) -> int | None:
    """:func:`samples_needed` by simulation (see there); an n before the minima, or None."""
    n_run = min(len(s) for s in samples)
    scale = claim.interval in ("log-t", "log-boot-t")
    first = samples[0]
    # the effect's lower bound in standard errors: the noncentral t's EFFECT_CONFIDENCE bound on the
    # observed t (it allows for the spread's uncertainty too), on the log scale for a share
    if scale:
        m = float(first.mean())
        if m <= 0 or np.all(first == first[0]):
            return None
        centre, se, target = np.log(m), float(np.std(first, ddof=1) / np.sqrt(n_run) / m), np.log(claim.threshold)
    else:
        centre, se = estimate(claim.kind, samples), float(_plug_in_se(claim.kind, samples, "identity", None))
        target = claim.threshold
    if se == 0 or not np.isfinite(target):
        return None
    t_obs, df = abs(centre - target) / se, n_run - 1
    if stats.nct.cdf(t_obs, df, 0.0) < EFFECT_CONFIDENCE:
        return None
    from scipy.optimize import brentq

    nc = brentq(lambda x: stats.nct.cdf(t_obs, df, x) - EFFECT_CONFIDENCE, 0.0, t_obs + 10)
    toward = 1.0 if centre > target else -1.0
    bound = target + toward * nc * se
    if scale:
        bound = float(np.exp(bound))
    if (bound - claim.threshold) * (estimate(claim.kind, samples) - claim.threshold) <= 0:
        return None  # the bound does not exclude "no effect"
    if claim.kind == "mean":
        pools = (_moved(first, bound, claim.bounds, scale),)
    else:
        other = samples[1]
        pools = (_moved(first, other.mean() + bound, claim.bounds, False), other)
    wanted = "reproduced" if claimed else "not reproduced"
    rng = np.random.default_rng(RANDOM_STATE)
    resamples = min(n_resamples, SIMULATED_RESAMPLES)

    def power(n: int) -> float:
        drawn = tuple(pool[rng.integers(len(pool), size=(NEEDED_RUNS, n))] for pool in pools)
        low, high = rule_intervals(claim, drawn, resamples)
        return float(np.mean(verdicts(claim.side, claim.threshold, low, high) == wanted))

    # climb a grid of n until the power is reached, then bisect between the last two points
    below = 1
    for n in SIMULATED_GRID:
        if power(n) >= POWER:
            lo, hi = below + 1, n
            while lo < hi:
                mid = (lo + hi) // 2
                lo, hi = (lo, mid) if power(mid) >= POWER else (mid + 1, hi)
            return lo
        below = n
    return None


def probability_of_improvement(claim: Claim | str, samples: tuple[np.ndarray, ...],
                               n_resamples: int = N_RESAMPLES) -> tuple[float, float, float]:
    """For a rule comparing two methods' seeds (F2b, F4c, F4d, F6c): the probability that a seed
    of the first lies on the claimed side of a seed of the second (ties count half; the
    Mann-Whitney U over n_a n_b, as rliable reports it), with its 95% percentile bootstrap interval
    over each method's seeds; NaNs for the other rules."""
    claim = _BY_ID[claim] if isinstance(claim, str) else claim
    if claim.kind != "difference":
        return float("nan"), float("nan"), float("nan")
    a, b = (np.asarray(s, dtype=float) for s in samples)
    sign = 1.0 if claim.side == ">" else -1.0

    def prob(x, y, axis=-1):
        d = sign * (x[..., :, None] - y[..., None, :])
        return ((d > 0) + 0.5 * (d == 0)).mean(axis=(-2, -1))

    value = float(prob(a, b))
    if np.all(a == a[0]) and np.all(b == b[0]):
        return value, value, value
    res = _bootstrap((a, b), prob, "percentile", n_resamples, RANDOM_STATE, a.size * b.size)
    return value, float(res.confidence_interval.low), float(res.confidence_interval.high)


# -- the tables' samples ---------------------------------------------------------------------------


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


def rule_samples(episodes: pd.DataFrame, values: pd.DataFrame | None, trajectories: pd.DataFrame | None,
                 total_steps: int) -> dict[str, tuple[np.ndarray, ...] | str]:
    """Per rule id, the samples its statistic is computed from (one array per method: per-seed
    values, or seeds x cells maps for F6a, or per-start agreement for F8), or the reason it
    cannot be computed. The one place where the tables become the rules' samples."""
    evals = _episode_means(episodes)
    window = _window(evals, total_steps)
    out: dict[str, tuple[np.ndarray, ...] | str] = {}

    def seeds(method, mode, metric="return"):
        return _seeds(window, method, mode, metric)

    def single(cid, method, mode, metric="return"):
        s = seeds(method, mode, metric)
        out[cid] = (s.to_numpy(),) if len(s) else f"no {method} {mode} runs"

    def between(cid, a, b, mode):
        sa, sb = seeds(a, mode), seeds(b, mode)
        out[cid] = (sa.to_numpy(), sb.to_numpy()) if len(sa) and len(sb) else f"needs {a} and {b}"

    single("F1a", "sac", "with_cbf")
    single("F1b", "sac", "without_cbf")
    single("F2a", "cbf_filter", "with_cbf")
    between("F2b", "cbf_filter", "sac", "with_cbf")
    paired = (seeds("cbf_filter", "without_cbf") - seeds("cbf_filter", "with_cbf")).dropna()
    out["F2c"] = (paired.to_numpy(),) if len(paired) else "no cbf_filter runs"
    single("F3a", "cbf_reward", "with_cbf")
    single("F3b", "cbf_reward", "without_cbf")
    single("F4a", "cbf_decay", "with_cbf")
    single("F4b", "cbf_decay", "without_cbf")
    between("F4c", "cbf_decay", "cbf_filter", "without_cbf")
    rd, rf = _first_reach(evals, "cbf_decay", total_steps), _first_reach(evals, "cbf_filter", total_steps)
    out["F4d"] = (rd.to_numpy(), rf.to_numpy()) if len(rd) and len(rf) else "needs cbf_decay and cbf_filter"
    single("F5", "cbf_decay", "with_cbf", "zone_share")
    out.update(_value_samples(values, total_steps))
    single("F7", "cbf_decay", "without_cbf", "recovered")
    out["F8"] = _trajectory_samples(trajectories)
    return out


def _value_samples(values: pd.DataFrame | None, total_steps: int) -> dict[str, tuple[np.ndarray, ...] | str]:
    if values is None:
        return {cid: "no value grids" for cid in ("F6a", "F6b", "F6c")}
    out: dict[str, tuple[np.ndarray, ...] | str] = {}
    early = int(round(0.2 * total_steps))
    decay_early, _ = _maps(values, "cbf_decay", early, "obstacle")
    filter_late, _ = _maps(values, "cbf_filter", total_steps, "obstacle")
    out["F6a"] = ((decay_early, filter_late) if decay_early.size and filter_late.size else
                  f"needs cbf_decay maps at step {early} and cbf_filter maps at step {total_steps}")
    decay_late, inside = _maps(values, "cbf_decay", total_steps, "obstacle")
    out["F6b"] = (_contrast(decay_late, inside),) if decay_late.size else f"needs cbf_decay maps at step {total_steps}"
    filter_goal, inside_f = _maps(values, "cbf_filter", total_steps, "goal")
    decay_goal, inside_d = _maps(values, "cbf_decay", total_steps, "goal")
    out["F6c"] = ((_contrast(filter_goal, inside_f), _contrast(decay_goal, inside_d))
                  if filter_goal.size and decay_goal.size else
                  f"needs cbf_filter and cbf_decay maps facing the goal at step {total_steps}")
    return out


def _trajectory_samples(trajectories: pd.DataFrame | None) -> tuple[np.ndarray, ...] | str:
    if trajectories is None or trajectories.empty:
        return "no trajectory table"
    runs = trajectories.drop_duplicates(["method", "plant", "start"]).pivot_table(
        index=["method", "start"], columns="plant", values="outcome", aggfunc="first")
    if not {"sim", "real"} <= set(runs.columns):
        return "needs sim and real runs"
    runs = runs.dropna(subset=["sim", "real"])
    policy = pd.factorize(runs.index.get_level_values("method"))[0].astype(float)
    return (runs["sim"] == runs["real"]).to_numpy(dtype=float), policy


# -- the samples, stored -----------------------------------------------------------------------------


def save_samples(samples: dict[str, tuple[np.ndarray, ...] | str], path: str | Path) -> None:
    """The rules' samples as one ``.npz`` (``<id>__<i>`` per array, rounded to 6 digits): what a
    verdict was computed from, so that a calibration (``bench/claims_calibration.py --run``) or a
    re-judgement needs no rerun. Rules not computed are left out."""
    import io
    import zipfile

    arrays = {f"{cid}__{i}": np.round(np.asarray(a, dtype=float), 6)
              for cid, parts in samples.items() if not isinstance(parts, str) for i, a in enumerate(parts)}
    # numpy's savez stamps each member with the time of writing; a fixed stamp keeps the file's
    # bytes a function of its numbers (CI compares two runs' tables byte for byte)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, array, allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, buffer.getvalue())


def load_samples(path: str | Path) -> dict[str, tuple[np.ndarray, ...]]:
    """The rules' samples stored by :func:`save_samples`."""
    with np.load(path, allow_pickle=False) as data:
        out: dict[str, list] = {}
        for key in sorted(data.files, key=lambda k: (k.split("__")[0], int(k.split("__")[1]))):
            out.setdefault(key.split("__")[0], []).append(data[key])
    return {cid: tuple(parts) for cid, parts in out.items()}


#: Per rule, what each of its samples is (the per-seed figure's labels).
SAMPLE_LABELS = {
    "F1a": ("sac",), "F1b": ("sac",), "F2a": ("cbf_filter",), "F2b": ("cbf_filter", "sac"),
    "F2c": ("cbf_filter w/o - w/ CBF",), "F3a": ("cbf_reward",), "F3b": ("cbf_reward",), "F4a": ("cbf_decay",),
    "F4b": ("cbf_decay",), "F4c": ("cbf_decay", "cbf_filter"), "F4d": ("cbf_decay", "cbf_filter"),
    "F5": ("cbf_decay",), "F6a": ("cbf_decay seed at 0.2 T vs cbf_filter mean at T",), "F6b": ("cbf_decay",),
    "F6c": ("cbf_filter", "cbf_decay"), "F7": ("cbf_decay",), "F8": ("starts",),
}


def per_seed_table(samples: dict[str, tuple[np.ndarray, ...] | str]) -> pd.DataFrame:
    """The rules' per-seed values in one tidy table (id, sample, label, index, value, threshold): a
    seed's value for the one-method rules, each method's seeds for the pairwise ones, each Decay
    seed's early map's correlation with Filter's seed-averaged map for F6a, each start's agreement
    (per policy) for F8. What the per-seed figure draws; not what a verdict reads (F6a's statistic
    averages the maps first)."""
    rows = []
    for c in CLAIMS:
        got = samples.get(c.id)
        if got is None or isinstance(got, str):
            continue
        if c.kind == "correlation":
            parts = (_rowwise_corr(got[0], got[1].mean(axis=0)[None, :]),)
        elif c.kind == "proportion":
            parts = (got[0],)
        else:
            parts = got
        for i, part in enumerate(parts):
            label = SAMPLE_LABELS[c.id][i]
            rows += [{"id": c.id, "sample": i, "label": label, "index": j, "value": float(v),
                      "threshold": c.threshold, "kind": c.kind} for j, v in enumerate(np.asarray(part, dtype=float))]
    return pd.DataFrame(rows, columns=["id", "sample", "label", "index", "value", "threshold", "kind"])


# -- the table ---------------------------------------------------------------------------------------


def claims(episodes: pd.DataFrame, values: pd.DataFrame | None, trajectories: pd.DataFrame | None,
           total_steps: int, needed: bool = True, ids: tuple[str, ...] | None = None,
           samples: dict[str, tuple[np.ndarray, ...] | str] | None = None) -> pd.DataFrame:
    """The claims table of SPEC section 6 for a run of ``total_steps`` training steps (T).

    ``episodes``: the evaluation table (one row per episode: method, seed, step, mode, return,
    goal_reached, collision_steps, zone_share); ``values``: per-seed value grids (method, seed,
    step, facing, x, y, in_obstacle, value); ``trajectories``: the w/o CBF trajectory table
    (method, plant, start, outcome). A None table leaves its claims not computed. ``needed``:
    fill ``n_needed`` (:func:`samples_needed`) for every inconclusive rule with enough samples;
    ``ids``: only these rules; ``samples``: :func:`rule_samples` of these tables, where already made.
    """
    if samples is None:
        samples = rule_samples(episodes, values, trajectories, total_steps)
    voids = range_checks(episodes, total_steps) if episodes is not None else {}
    rows = []
    for c in CLAIMS:
        if ids is not None and c.id not in ids:
            continue
        row = {"id": c.id, "finding": c.finding, "statistic": c.statistic, "claimed": f"{c.side} {c.threshold:g}",
               "threshold": c.threshold, "n_needed": "", "p_value": float("nan"), "holm": "",
               "prob_improvement": float("nan"), "pi_low": float("nan"), "pi_high": float("nan"), "note": ""}
        got = samples[c.id]
        if isinstance(got, str):
            row.update(value=float("nan"), ci_low=float("nan"), ci_high=float("nan"), interval="", n="0",
                       verdict="not computed", note=got)
        else:
            j = judge(c, got, void=voids.get(c.id, ""))
            rule, _ = rule_for(c, got, voids.get(c.id, ""))
            row.update(value=j.value, ci_low=j.low, ci_high=j.high, interval=j.interval, n=j.n, verdict=j.verdict,
                       note=j.note)
            if c.kind == "correlation" and min(len(a) for a in got) >= 2:
                row["note"] = "; ".join(filter(None, [j.note, F6A_SCOPE.format(
                    n=min(len(a) for a in got), rho=noise_free_correlation(*got))]))
            if not (np.isnan(j.low) or np.isnan(j.high)):
                # a rule that may not say "reproduced" on this many samples tests nothing: p = 1
                may = min(len(a) for a in got) >= rule.reproduced_from
                row["p_value"] = p_value(rule, got) if may else 1.0
            row["prob_improvement"], row["pi_low"], row["pi_high"] = probability_of_improvement(c, got)
            if needed and j.verdict == "inconclusive" and not (np.isnan(j.low) or np.isnan(j.high)):
                size = samples_needed(rule, got)
                row["n_needed"] = f"{size}" if size is not None else f"> {max_needed(rule)}"
        rows.append(row)
    table = pd.DataFrame(rows, columns=list(COLUMNS))
    judged = table["verdict"] != "not computed"
    family = holm(dict(zip(table.loc[judged, "id"], table.loc[judged, "p_value"])))
    table["holm"] = [("survives" if family[i] else "does not survive") if v == "reproduced" else ""
                     for i, v in zip(table["id"], table["verdict"])]
    return table


def along_run_claims(episodes: pd.DataFrame, values: pd.DataFrame | None, trajectories: pd.DataFrame | None,
                     steps: list[int], total_steps: int) -> pd.DataFrame:
    """The verdicts along one run of length ``total_steps``: at each evaluation step, as if the run's
    evaluations stopped there (the final window moves with it), for the rules whose meaning does
    not depend on T (:data:`ALONG_RUN`). CBF Decay's rules are left out: its beta is tied to T,
    so a step of a longer run is not a shorter run (the budget sweep trains those).
    """
    parts = []
    for step in steps:
        table = claims(episodes[episodes["step"] <= step], values, None, step, needed=False, ids=ALONG_RUN)
        table.insert(0, "step", step)
        table.insert(1, "total_steps", total_steps)
        parts.append(table)
    return pd.concat(parts, ignore_index=True)


#: The findings the budget sweep is drawn for: CBF Decay's, whose meaning depends on T.
BUDGET_IDS = ("F4a", "F4b", "F4c", "F4d", "F5", "F7")


def budget_sweep(tables: dict[str, pd.DataFrame], budgets: dict[str, int]) -> pd.DataFrame:
    """The claims of runs trained to different lengths in one tidy table: per variant (its T in
    ``budgets``) and rule, the value, interval, verdict and samples, sorted by T."""
    parts = [table.assign(variant=name, total_steps=int(budgets[name])) for name, table in tables.items()]
    out = pd.concat(parts, ignore_index=True)
    first = ["variant", "total_steps"]
    return out[first + [c for c in out.columns if c not in first]].sort_values(["total_steps", "id"], kind="stable",
                                                                              ignore_index=True)


def _cell(value: float, low: float, high: float) -> str:
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.3g} [no interval]" if np.isnan(low) or np.isnan(high) else f"{value:.3g} [{low:.3g}, {high:.3g}]"


def family_size(table: pd.DataFrame) -> int:
    """The rules a claims table judged (its Holm family): those not "not computed"."""
    return int((table["verdict"] != "not computed").sum())


def markdown(table: pd.DataFrame, preface: str = "") -> str:
    """The claims table as Markdown: id, finding, claimed, value [95% interval], interval method, n,
    verdict and the seeds an inconclusive verdict needs; ``preface``: a line above it (a table
    re-judged after the fact says so there)."""
    shown = pd.DataFrame({
        "id": table["id"], "finding": table["finding"], "claimed": table["claimed"],
        "value [95% CI]": [_cell(v, lo, hi) for v, lo, hi in zip(table["value"], table["ci_low"], table["ci_high"])],
        "interval": table["interval"].fillna(""), "n": table["n"], "verdict": table["verdict"],
        "seeds needed": table["n_needed"].fillna("").astype(str),
        f"Holm ({family_size(table)})": table["holm"].fillna("") if "holm" in table else "",
        "P(improvement) [95% CI]": [_cell(v, lo, hi) if np.isfinite(v) else "" for v, lo, hi in
                                    zip(table.get("prob_improvement", np.nan), table.get("pi_low", np.nan),
                                        table.get("pi_high", np.nan))] if "prob_improvement" in table else "",
    })
    notes = [f"- {i}: {n}" for i, n in zip(table["id"], table["note"]) if isinstance(n, str) and n]
    legend = (f"\n\"seeds needed\": for an inconclusive verdict, the fresh seeds per method (starts, for F8), judged alone "
              f"(not added to these: that would be optional stopping), at which the rule's test has {POWER:.0%} power: a "
              f"safeguard power analysis at the {EFFECT_CONFIDENCE:.0%} lower confidence bound of the observed effect "
              f"(noncentral t for the t-se rules, simulation with the rule's own interval for the others); "
              f"\"> N\" where the bound does not exclude no effect or needs more than N. "
              "\"Holm\": whether a \"reproduced\" survives Holm's correction over the rules judged in this table (one-sided "
              "p-values at the rules' 2.5% level); the verdicts themselves are SPEC section 6's, uncorrected. "
              "\"P(improvement)\": for a rule comparing two methods, the chance that a seed of the first lies on the "
              "claimed side of a seed of the second, with its bootstrap interval.\n")
    family = (f"\nThe family: {family_size(table)} rules judged here; if every one sat at its boundary, the chance of at "
              "least one false \"reproduced\" is at most the sum of their calibrated bounds (Bonferroni, valid however "
              "the rules depend on each other: they share their runs), `docs/figures/calibration/calibration.md`.\n")
    head = f"{preface}\n\n" if preface else ""
    return (head + shown.to_markdown(index=False) + "\n" + legend + family
            + ("\n" + "\n".join(notes) + "\n" if notes else ""))


def by_variant(tables: dict[str, pd.DataFrame]) -> str:
    """The claims of several variants side by side, as Markdown: one row per finding, one
    column per variant, each cell "verdict: value [95% interval]"."""
    first = next(iter(tables.values()))
    shown = pd.DataFrame({"id": first["id"], "claimed": first["claimed"]})
    for name, table in tables.items():
        table = table.set_index("id").loc[first["id"]]
        shown[name] = [f"{v}: {_cell(x, lo, hi)}"
                       for v, x, lo, hi in zip(table["verdict"], table["value"], table["ci_low"], table["ci_high"])]
    counts = {name: t["verdict"].value_counts() for name, t in tables.items()}
    lines = [f"- {name}: " + ", ".join(f"{c[v]} {v}" for v in ("reproduced", "not reproduced", "inconclusive",
                                                                  "not computed") if v in c)
             for name, c in counts.items()]
    return shown.to_markdown(index=False) + "\n\n" + "\n".join(lines) + "\n"
