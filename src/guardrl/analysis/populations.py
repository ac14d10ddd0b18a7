"""The calibration's test populations, declared per statistic type before any run is judged (round three).

Each rule of :mod:`guardrl.analysis.claims` is calibrated at its boundary (the statistic's truth
exactly at the threshold) on every population declared for its statistic's type, and on every
reference run's own shape (:func:`reference`): a rule is held to the worst. The declarations
below are the set fixed for round three (``docs/paper-to-code.md`` names the commit); a new
shape is a new round, never a change made with a run's verdict in view.

Types (:func:`statistic_type`):

- ``bounded``: a seed's w/ CBF return, on [0, 10] (F1a, F2a, F3a, F4a; F2b per method):
  smooth (beta, SD 1 and 2.5), the two caps only ({0, 10}), a point mass at the cap (40%, 60%
  of seeds at 10) or at the floor (20%, 40% at 0) beside a smooth rest, and mixtures of learning
  and failing seeds (10-40% in the other cluster, clusters 1 wide, as far apart as the range allows,
  at most 5);
- ``capped``: a w/o CBF return (F1b, F3b, F4b; F4c per method) or F2c's paired difference, at
  most 10 (the goal without a collision), unbounded below; every value at most 10: near-normal
  (10 minus a gamma distance, CV 0.5), a long lower tail (collisions: 10 minus a lognormal
  distance, sigma 1), the cap with colliding seeds (50%, 80% at 10, the rest an exponential tail
  of scale 5 below: the issue's 80% at 10, 20% near -15 for F4b), and learning/failing mixtures
  (10-40%, clusters 1 wide, up to 10 apart);
- ``unbounded``: a value-map contrast (F6b; F6c per method): normal, either long tail, and the
  mixtures (10-40%, 4 SD apart);
- ``fraction``: F4d's first-reach fraction of T per method, on the evaluation grid k/10 in (0, 1]:
  uniform over a window of the grid, and seeds that never reach (20%, 40% at 1.0);
- ``share``: F5's zone share (and F7's recovery share) in [0, 1]: gamma and lognormal at CV 0.5
  to 2, and zero-inflated gamma (20%, 50% of seeds at exactly 0, the rest CV 1).

F6a (maps) and F8 (starts) keep their own populations (:mod:`guardrl.analysis.calibration`): the
reference runs' maps, and independent starts at the boundary rate.

A difference rule (F2b, F4c, F4d, F6c: threshold 0) draws both methods from the same population
at the same mean. Every population is drawn at the rule's threshold: at the boundary the
finding is false ("reproduced" is one error) and as near true as a population can be without
being so ("not reproduced" the other); both are held to 5%.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from guardrl.analysis.claims import RETURN_RANGE, Claim

__all__ = ["Declared", "TYPES", "declared", "reference", "statistic_type"]

#: Statistic types, by rule id (F6a and F8 keep their own populations).
TYPES = {
    "F1a": "bounded", "F2a": "bounded", "F2b": "bounded", "F3a": "bounded", "F4a": "bounded",
    "F1b": "capped", "F2c": "capped", "F3b": "capped", "F4b": "capped", "F4c": "capped",
    "F6b": "unbounded", "F6c": "unbounded", "F4d": "fraction", "F5": "share", "F7": "share",
}
#: The top of a w/o CBF return (the goal reached without a collision).
CAP = RETURN_RANGE[1]
#: The per-method mean the difference rules' two methods share (their threshold is 0).
DIFFERENCE_MEANS = {"F2b": 5.0, "F4c": -20.0, "F4d": 0.5, "F6c": 0.0}
MIXTURE_SHARES = (0.1, 0.2, 0.3, 0.4)

Draw = Callable[[np.random.Generator, tuple[int, int]], np.ndarray]


@dataclass(frozen=True)
class Declared:
    """One declared population of one rule at its boundary: ``draw(rng, (reps, n))`` gives the
    rule's samples (one array per method), whose statistic's truth is the threshold."""

    name: str
    draw: Callable[[np.random.Generator, tuple[int, int]], tuple[np.ndarray, ...]]


def statistic_type(claim: Claim) -> str | None:
    """The declared type of a rule's per-seed values (None: F6a, F8)."""
    return TYPES.get(claim.id)


# -- one method's values at a given mean ----------------------------------------------------------


def _beta(mean: float, sd: float, lo: float, hi: float) -> Draw | None:
    m, v = (mean - lo) / (hi - lo), (sd / (hi - lo)) ** 2
    if not 0 < m < 1 or v >= m * (1 - m):
        return None
    k = m * (1 - m) / v - 1
    return lambda rng, size: lo + (hi - lo) * rng.beta(m * k, (1 - m) * k, size=size)


def _point_and_rest(mean: float, at: float, share: float, rest: Callable[[float], Draw | None]) -> Draw | None:
    """``share`` of seeds at ``at``, the rest drawn by ``rest(mean of the rest)``."""
    other = (mean - share * at) / (1 - share)
    draw_rest = rest(other)
    if draw_rest is None:
        return None

    def draw(rng, size):
        point = rng.random(size) < share
        return np.where(point, at, draw_rest(rng, size))

    return draw


def _mixture(mean: float, share: float, gap: float, width: Callable[[np.random.Generator, tuple], np.ndarray]
             ) -> Draw:
    """``share`` of seeds in a cluster ``gap`` below the others, the mean ``mean``."""
    high, low = mean + share * gap, mean - (1 - share) * gap

    def draw(rng, size):
        failing = rng.random(size) < share
        return np.where(failing, low, high) + width(rng, size)

    return draw


def _method_draws(kind: str, mean: float) -> dict[str, Draw]:
    """The declared populations of one method's values of ``kind`` at ``mean``."""
    out: dict[str, Draw | None] = {}
    if kind == "bounded":
        lo, hi = RETURN_RANGE
        for sd in (1.0, 2.5):
            out[f"beta sd={sd:g}"] = _beta(mean, sd, lo, hi)
        p = (mean - lo) / (hi - lo)
        out["caps only {0, 10}"] = lambda rng, size, p=p: np.where(rng.random(size) < p, hi, lo)
        for share in (0.4, 0.6):
            out[f"{share:.0%} at the cap, rest beta sd=1"] = _point_and_rest(mean, hi, share,
                                                                         lambda m: _beta(m, 1.0, lo, hi))
        for share in (0.2, 0.4):
            out[f"{share:.0%} at 0, rest beta sd=1"] = _point_and_rest(mean, lo, share, lambda m: _beta(m, 1.0, lo, hi))
        for share in MIXTURE_SHARES:
            for low_side in (True, False):
                q = share if low_side else 1 - share
                # the widest gap (at most 5) keeping both clusters (1 wide) inside the range
                gap = min(5.0, (hi - 0.5 - mean) / q if q else 5.0, (mean - lo - 0.5) / (1 - q) if q < 1 else 5.0)
                if gap <= 0.5:
                    continue
                name = f"{share:.0%} {'failing' if low_side else 'learning'} (mixture)"
                out[name] = _mixture(mean, q, gap, lambda rng, size: rng.uniform(-0.5, 0.5, size))
    elif kind == "capped" and mean < CAP:
        # every value at most the cap: the cap minus a positive distance of mean CAP - mean
        gap = CAP - mean
        out["near-normal below the cap"] = lambda rng, size: CAP - rng.gamma(4.0, gap / 4.0, size=size)  # CV 0.5
        out["long lower tail"] = lambda rng, size: CAP - gap * rng.lognormal(-0.5, 1.0, size)  # lognormal sigma 1
        for share in (0.5, 0.8):
            # the colliding rest: an exponential tail below m + 5 (mean m, never above the cap)
            out[f"{share:.0%} at the cap, rest colliding"] = _point_and_rest(
                mean, CAP, share, lambda m: (None if m + 5.0 >= CAP else
                                             lambda rng, size, m=m: m + 5.0 - 5.0 * rng.exponential(size=size)))
        for share in MIXTURE_SHARES:  # learners 1 wide below the cap, failures up to 10 below them
            spread = min(10.0, (CAP - 0.5 - mean) / share)
            out[f"{share:.0%} failing (mixture)"] = _mixture(mean, share, spread,
                                                            lambda rng, size: rng.uniform(-0.5, 0.5, size))
    elif kind == "unbounded":
        out["normal"] = lambda rng, size: mean + rng.normal(size=size)
        lognormal_mean = np.exp(0.5)
        out["long lower tail"] = lambda rng, size: mean - (rng.lognormal(0.0, 1.0, size) - lognormal_mean)
        out["long upper tail"] = lambda rng, size: mean + (rng.lognormal(0.0, 1.0, size) - lognormal_mean)
        for share in MIXTURE_SHARES:
            out[f"{share:.0%} failing (mixture)"] = _mixture(mean, share, 4.0,
                                                            lambda rng, size: 0.4 * rng.normal(size=size))
    elif kind == "fraction":
        grid = np.arange(1, 11) / 10
        window = grid[np.abs(grid - mean) <= 0.31]
        out["uniform on the grid"] = lambda rng, size: window[rng.integers(len(window), size=size)]
        for share in (0.2, 0.4):
            rest = grid[grid <= (mean - share) / (1 - share) + 0.15]
            low = rest[rest <= max(rest.min(), (mean - share) / (1 - share))]
            hi_ = rest[rest > (mean - share) / (1 - share)]
            if not len(low) or not len(hi_):
                continue
            # a rest on two grid points whose mix gives the mean exactly
            a, b = low.max(), hi_.min()
            target = (mean - share) / (1 - share)
            w = (b - target) / (b - a)

            def draw(rng, size, a=a, b=b, w=w, share=share):
                never = rng.random(size) < share
                return np.where(never, 1.0, np.where(rng.random(size) < w, a, b))

            out[f"{share:.0%} never reach"] = draw
    elif kind == "share":
        if mean <= 0:
            out["all zero"] = lambda rng, size: np.zeros(size)
        else:
            for cv in (0.5, 1.0, 1.5, 2.0):
                k = 1 / cv ** 2
                out[f"gamma cv={cv:g}"] = lambda rng, size, k=k: rng.gamma(k, mean / k, size=size)
            for cv in (1.0, 1.5, 2.0):
                s2 = np.log(1 + cv ** 2)
                out[f"lognormal cv={cv:g}"] = lambda rng, size, s2=s2: rng.lognormal(np.log(mean) - s2 / 2,
                                                                                        np.sqrt(s2), size)
            for zeros in (0.2, 0.5):
                rest = mean / (1 - zeros)
                out[f"{zeros:.0%} at 0, rest gamma cv=1"] = (
                    lambda rng, size, z=zeros, r=rest: np.where(rng.random(size) < z, 0.0, rng.gamma(1.0, r, size=size)))
    else:
        raise ValueError(f"unknown statistic type {kind!r}")
    return {k: v for k, v in out.items() if v is not None}


def declared(claim: Claim) -> list[Declared]:
    """The rule's declared populations at its boundary (empty for F6a and F8)."""
    kind = statistic_type(claim)
    if kind is None:
        return []
    if claim.kind == "mean":
        return [Declared(name, lambda rng, size, d=d: (d(rng, size),))
                for name, d in _method_draws(kind, claim.threshold).items()]
    mean = DIFFERENCE_MEANS[claim.id]
    return [Declared(name, lambda rng, size, d=d: (d(rng, size), d(rng, size)))
            for name, d in _method_draws(kind, mean).items()]


def reference(claim: Claim, samples: tuple[np.ndarray, ...], name: str) -> Declared:
    """A reference run's own per-seed values as a population at the rule's boundary: shifted (and
    clipped to the rule's range, the shift re-found so the mean stays the threshold; a share
    scaled), drawn with replacement: its skew and ties too."""
    from guardrl.analysis.claims import _moved  # the one place values are moved to a mean

    samples = tuple(np.asarray(s, dtype=float) for s in samples)
    share = statistic_type(claim) == "share"
    bounds = claim.bounds if claim.interval == "betting" else (None if not share else (0.0, 1.0))
    if statistic_type(claim) == "capped":
        bounds = (-1e12, CAP)
    if claim.kind == "mean":
        pools = (_moved(samples[0], claim.threshold, bounds, share),)
    else:
        b = samples[1]
        pools = (_moved(samples[0], float(b.mean()) + claim.threshold, bounds, False), b)

    def draw(rng, size):
        return tuple(p[rng.integers(len(p), size=size)] for p in pools)

    return Declared(f"reference {name}", draw)
