"""Calibration of the verdicts: each rule of :mod:`guardrl.analysis.claims` on synthetic runs of known truth.

Round three (``bench/claims_calibration.py``) draws the means', differences' and shares' populations
from :mod:`guardrl.analysis.populations` (declared per statistic type, plus the reference runs);
this module keeps F6a's map populations and F8's starts, which it still draws, and the helpers
(:func:`upper_bound`). What follows is round two's account of its populations.

SPEC section 6: at the threshold (the finding false at its boundary) "reproduced" must come out
at most 5% of the time, and intervals must cover the true value. This module builds, for every
rule, a population of per-seed values shaped like a real run's (its per-seed samples, as
:func:`guardrl.analysis.claims.rule_samples` gives them) but centred on a chosen truth, draws
synthetic runs from it and applies the rule's own interval and verdict to each.

Populations (``truth`` is the value of the rule's statistic in the population):

- one-sample means, shape ``smooth`` (the default): normal with the run's per-seed SD and mean
  ``truth``; shares that cannot be negative (F5, F7) gamma with the run's coefficient of
  variation. Shape ``empirical``: the run's own per-seed values shifted to mean ``truth`` (shares
  scaled), drawn with replacement: their skew and ties too, a harsher test at 10 seeds (a draw
  that misses the run's one or two outlying seeds looks decisive to any interval);
- differences of two methods: each method's population as above, the first's mean set so that
  the difference of the population means is ``truth``;
- F8: each of the run's starts agrees with probability ``truth`` (independent starts);
- F6a: the run's seed-averaged maps of each method, the Decay map re-mixed so that the
  noise-free correlation is rho (its part along Filter's map and its part orthogonal to it,
  the run's own spatial structure), plus per-seed noise drawn as Gaussian with the run's
  empirical cross-cell covariance of its seed maps (random combinations of its residual maps).
  The truth is the statistic's expectation at the run's number of seeds, E[r_n], found by
  bisection on rho; E[r_n] < rho (averaging noisy maps attenuates the correlation), so a
  verdict on E[r_n] is conservative for the noise-free claim. Where the run's maps are so noisy
  that E[r_n] cannot reach the threshold with a margin, the noise is scaled down
  (:func:`map_noise`; the factor is reported).

States: ``boundary`` (truth at the threshold: the finding is false), ``true`` and ``false`` by
a margin of 3 standard errors of the statistic at the run's sample size, or half the way to a
bound of the statistic's range where that is nearer (a share lies in [0, 1]; F6a's E[r_n] below
what the run's noise allows); a share cannot be below 0, so F7 has no "false by a margin".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from scipy import stats

from guardrl.analysis.claims import CLAIMS, Claim, clopper_pearson, estimate, interval, intervals, verdict_on, verdicts

__all__ = ["SCALED", "SHAPES", "STATES", "Population", "calibrate", "map_noise", "population",
           "states", "upper_bound"]

#: Rules whose per-seed values are shares (>= 0): their populations are scaled, not shifted.
SCALED = ("F5", "F7")

#: Population shapes: ``smooth`` (the run's per-seed spread: normal, or gamma for shares) and
#: ``empirical`` (the run's own per-seed values, shifted or scaled: its skew and ties too).
SHAPES = ("smooth", "empirical")

#: The states of the truth each rule is calibrated at.
STATES = ("boundary", "true", "false")

Sampler = Callable[[np.random.Generator, int], tuple[np.ndarray, ...]]


@dataclass(frozen=True)
class Population:
    """Synthetic runs of one rule: ``draw(rng, n)`` gives samples of n per method whose statistic's
    truth is ``truth``; ``n`` is the run's own sample size."""

    claim: Claim
    truth: float
    draw: Sampler
    n: int


def _resample(values: np.ndarray) -> Callable[[np.random.Generator, int | tuple[int, ...]], np.ndarray]:
    return lambda rng, size: values[rng.integers(len(values), size=size)]


def upper_bound(count: int, reps: int, confidence: float = 0.95) -> float:
    """The one-sided Clopper-Pearson upper confidence bound of a rate seen ``count`` times in ``reps``."""
    return 1.0 if count >= reps else float(stats.beta.ppf(confidence, count + 1, reps - count))


def _policies(agree: np.ndarray, policy: np.ndarray, truth: float, spread: bool) -> Sampler:
    """F8's starts: each policy agrees at its own fixed rate, its starts independently (F8's scope:
    these trained policies). ``spread``: the run's per-policy rates moved together (clipped to
    [0, 1]) until their mean is ``truth``; else every policy at ``truth``. n starts are shared
    among the policies as the run shares them."""
    labels, codes0, counts = np.unique(np.asarray(policy), return_inverse=True, return_counts=True)
    rates = np.array([np.mean(np.asarray(agree)[codes0 == j]) for j in range(len(labels))])
    if spread:
        lo, hi = -1.0, 1.0
        for _ in range(60):  # the shift whose clipped rates average truth
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.clip(rates + mid, 0, 1).mean() < truth else (lo, mid)
        rates = np.clip(rates + 0.5 * (lo + hi), 0, 1)
    else:
        rates = np.full(len(labels), truth)

    def draw(rng, size):
        reps, n = (1, size) if np.isscalar(size) else size
        sizes = np.floor(counts / counts.sum() * n).astype(int)
        sizes[: n - sizes.sum()] += 1
        codes = np.repeat(np.arange(len(labels)), sizes)
        agree_ = (rng.random((reps, n)) < rates[codes]).astype(float)
        return (agree_[0] if np.isscalar(size) else agree_), codes.astype(float)

    return draw


def _map_population(claim: Claim, maps: tuple[np.ndarray, np.ndarray], rho: float, noise: float = 1.0) -> Sampler:
    decay, filt = (np.asarray(m, dtype=float) for m in maps)
    mu_d, mu_f = decay.mean(axis=0), filt.mean(axis=0)
    zf = (mu_f - mu_f.mean()) / mu_f.std()
    resid = mu_d - mu_d.mean()
    orth = resid - (resid @ zf) / (zf @ zf) * zf
    zo = orth / orth.std() if orth.std() > 0 else np.roll(zf, 1)
    mixed = mu_d.mean() + mu_d.std() * (rho * zf + np.sqrt(max(0.0, 1 - rho * rho)) * zo)
    res_d, res_f = noise * (decay - mu_d), noise * (filt - mu_f)

    def draw(rng, n):
        def seed_noise(res):  # Gaussian with the residuals' empirical covariance (ddof 1)
            return rng.normal(size=(n, len(res))) @ res / np.sqrt(max(1, len(res) - 1))
        return mixed + seed_noise(res_d), mu_f + seed_noise(res_f)

    return draw


def _expected_r(draw: Sampler, n: int, draws: int = 400, seed: int = 0) -> float:
    rng = np.random.default_rng(seed)
    return float(np.mean([estimate("correlation", draw(rng, n)) for _ in range(draws)]))


def map_noise(claim: Claim, samples: tuple[np.ndarray, ...]) -> float:
    """F6a: the factor on the run's per-seed map noise used by the calibration: 1 (the run's own)
    where the boundary E[r_n] = threshold is reachable with some margin above it (E[r_n] at
    rho -> 1 at least threshold + (1 - threshold) / 2), else the largest of 0.8, 0.6, ... that
    makes it so (a run whose maps are nearly flat cannot put the finding at its boundary)."""
    n = min(len(s) for s in samples)
    need = claim.threshold + 0.5 * (1 - claim.threshold)
    for noise in (1.0, 0.8, 0.6, 0.45, 0.3, 0.2, 0.1, 0.05):
        if _expected_r(_map_population(claim, samples, 0.999, noise), n, draws=200) >= need:
            return noise
    return 0.05


def population(claim: Claim, samples: tuple[np.ndarray, ...], truth: float, n: int | None = None,
               noise: float = 1.0, shape: str = "smooth", cv: float | None = None) -> Population:
    """Synthetic runs of ``claim`` shaped like the run ``samples`` came from, with the statistic's truth at
    ``truth`` (for F6a: E[r_n] at ``n`` seeds, the run's own number by default, with the run's
    per-seed map noise times ``noise``). ``cv``: a share's smooth population with this coefficient
    of variation instead of the run's. F8 (``shape``): ``smooth`` keeps the run's per-policy
    rates (moved to ``truth``), ``empirical`` puts every policy at ``truth``."""
    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    n = n or min(len(s) for s in samples)
    if claim.kind == "correlation":
        lo, hi = -0.999, 0.999
        for _ in range(30):  # bisection on rho for E[r_n] = truth (monotone in rho)
            mid = 0.5 * (lo + hi)
            below = _expected_r(_map_population(claim, samples, mid, noise), n) < truth
            lo, hi = (mid, hi) if below else (lo, mid)
        return Population(claim, truth, _map_population(claim, samples, 0.5 * (lo + hi), noise), n)
    if claim.kind == "proportion":  # smooth: the run's per-policy rates; empirical: one rate for all
        return Population(claim, truth, _policies(samples[0], samples[1], truth, shape == "smooth"), n)
    if shape not in SHAPES:
        raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
    if claim.kind == "mean":
        v = samples[0]
        if shape == "empirical":
            pick = _resample(_centred(claim, v, truth))
        else:
            pick = _smooth(claim, v, truth, cv)
        return Population(claim, truth, lambda rng, k: (pick(rng, k),), n)
    a, b = samples
    if shape == "empirical":
        pa, pb = _resample(a - a.mean() + b.mean() + truth), _resample(b)
    else:
        pa, pb = _smooth(claim, a, b.mean() + truth), _smooth(claim, b, b.mean())
    return Population(claim, truth, lambda rng, k: (pa(rng, k), pb(rng, k)), n)


def _centred(claim: Claim, v: np.ndarray, truth: float) -> np.ndarray:
    if claim.id in SCALED:
        return v * (truth / v.mean()) if v.mean() > 0 else np.full_like(v, truth)
    return v - v.mean() + truth


def _smooth(claim: Claim, v: np.ndarray, mean: float, cv: float | None = None) -> Callable:
    """A continuous population with the run's per-seed spread: normal with its SD (ddof 1); for a
    share (>= 0), gamma with its coefficient of variation (or ``cv``)."""
    sd = float(np.std(v, ddof=1)) if len(v) > 1 else 0.0
    if claim.id in SCALED:
        if cv is None:
            cv = sd / v.mean() if v.mean() > 0 else 0.0
        if cv == 0 or mean <= 0:
            return lambda rng, k: np.full(k, mean)
        shape_k = 1.0 / cv ** 2
        return lambda rng, k: rng.gamma(shape_k, mean / shape_k, size=k)
    return lambda rng, k: mean + sd * rng.normal(size=k)


def _standard_error(claim: Claim, samples: tuple[np.ndarray, ...], noise: float = 1.0) -> float:
    if claim.kind == "correlation":
        draw = population(claim, samples, claim.threshold, noise=noise).draw
        rng = np.random.default_rng(1)
        n = min(len(s) for s in samples)
        return float(np.std([estimate("correlation", draw(rng, n)) for _ in range(400)]))
    if claim.kind == "proportion":
        return float(np.sqrt(claim.threshold * (1 - claim.threshold) / len(samples[0])))
    if claim.id in SCALED:
        v = samples[0]
        scale = claim.threshold / v.mean() if claim.threshold > 0 and v.mean() > 0 else 1.0
        return float(np.std(v * scale, ddof=1) / np.sqrt(len(v)))
    return float(np.sqrt(sum(np.var(s, ddof=1) / len(s) for s in samples)))


def states(claim: Claim, samples: tuple[np.ndarray, ...], noise: float = 1.0) -> dict[str, float | None]:
    """The truth of each state: the threshold, and 3 standard errors to the claimed side and away
    from it; None where the statistic's range excludes the state (a share below 0)."""
    se = _standard_error(claim, samples, noise)
    if se == 0:
        return {"boundary": claim.threshold, "true": None, "false": None}
    toward = 1.0 if claim.side == ">" else -1.0
    lower = 0.0 if (claim.id in SCALED or claim.id == "F8") else -np.inf
    upper = 1.0 if claim.id == "F8" else np.inf
    if claim.kind == "correlation":  # the most E[r_n] the run's noise allows (noise-free rho -> 1)
        upper = _expected_r(_map_population(claim, samples, 0.999, noise), min(len(s) for s in samples))
        if upper <= claim.threshold:
            raise ValueError(f"{claim.id}: with this run's per-seed noise E[r] is at most {upper:.3f}, below the "
                             f"threshold {claim.threshold}: no population puts the finding at its boundary")

    def place(direction):  # 3 standard errors, or half the way to a bound of the statistic's range
        bound = lower if direction < 0 else upper
        if claim.threshold == bound:
            return None
        return claim.threshold + direction * min(3 * se, 0.5 * abs(bound - claim.threshold))

    return {"boundary": claim.threshold, "true": place(toward), "false": place(-toward)}


def calibrate(claim: Claim, samples: tuple[np.ndarray, ...], reps: int = 500, n: int | None = None,
              method: str | None = None, state_names: tuple[str, ...] = STATES, seed: int = 0,
              shape: str = "smooth", cv: float | None = None, chunk: int = 500) -> list[dict]:
    """Per state: how often each verdict comes out over ``reps`` synthetic runs of ``n`` samples per
    method (the run's own n by default), and how often the interval covers the truth.

    ``method``: the interval method (the rule's own by default). The verdict is the rule's
    interval against its threshold, without the minimum-sample rule (so that n below it can be
    measured); ``judged_reproduced`` is the rate of "reproduced" as ``claims.judge`` gives
    it (:func:`guardrl.analysis.claims.verdict_on`: none below the rule's ``reproduced_from``),
    ``judged_ucb`` its one-sided 95% upper confidence bound (:func:`upper_bound`), what a rule is
    held to. Means, differences and F8 draw ``chunk`` runs at once and take their intervals in one
    batch (:func:`guardrl.analysis.claims.intervals`); F6a's maps one run at a time.
    """
    method = method or claim.interval
    rows = []
    noise = map_noise(claim, samples) if claim.kind == "correlation" else 1.0
    truths = states(claim, samples, noise)
    for state in state_names:
        truth = truths[state]
        if truth is None:
            rows.append({"id": claim.id, "state": state, "truth": np.nan, "n": n, "method": method, "noise": noise})
            continue
        pop = population(claim, samples, truth, n, noise, shape, cv)
        size = pop.n
        rng = np.random.default_rng([seed, CLAIMS.index(claim) if claim in CLAIMS else 99, STATES.index(state), size,
                                     SHAPES.index(shape), int(round(1e4 * (cv or 0)))])
        lows, highs, values = [], [], []
        if claim.kind == "correlation":
            for rep in range(reps):
                drawn = pop.draw(rng, size)
                low, high, _ = interval(claim.kind, drawn, method, seed=rep, bounds=claim.bounds)
                lows.append(low), highs.append(high), values.append(estimate(claim.kind, drawn))
        else:
            for start in range(0, reps, chunk):
                drawn = pop.draw(rng, (min(chunk, reps - start), size))
                if claim.kind == "proportion":
                    low, high = clopper_pearson(drawn[0])
                else:
                    low, high = intervals(claim.kind, drawn, method, seed=start, bounds=claim.bounds)
                lows.append(low), highs.append(high)
                values.append(np.mean(drawn[0], axis=-1) - (np.mean(drawn[1], axis=-1) if claim.kind == "difference"
                                                            else 0.0))
        low, high, value = (np.concatenate([np.atleast_1d(x) for x in part]) for part in (lows, highs, values))
        said = verdicts(claim.side, claim.threshold, low, high)
        # as judged: below the rule's minimum (or MIN_SAMPLES) no interval's "reproduced" is said
        judged = int((said == "reproduced").sum()) if verdict_on(claim, size, "reproduced") == "reproduced" else 0
        count = {v: float((said == v).mean()) for v in ("reproduced", "not reproduced", "inconclusive")}
        rows.append({"id": claim.id, "state": state, "truth": truth, "n": size, "method": method, "noise": noise,
                     "shape": shape if cv is None else f"cv={cv:.3g}", "reps": reps,
                     "reproduced_from": claim.reproduced_from, "reproduced": count["reproduced"],
                     "judged_reproduced": judged / reps, "judged_ucb": upper_bound(judged, reps),
                     "not_reproduced": count["not reproduced"], "inconclusive": count["inconclusive"],
                     "coverage": float(((low <= truth) & (truth <= high)).mean()),
                     "estimate_inside": float(((low <= value) & (value <= high)).mean())})
    return rows

