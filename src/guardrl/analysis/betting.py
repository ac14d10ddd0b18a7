"""Confidence bounds for the mean of a bounded variable by betting (Waudby-Smith & Ramdas 2024).

"Estimating means of bounded random variables by betting", JRSSB 86(1): 1-27, 2024, section 4
(the hedged capital process with predictable plug-in bets, "PrPl-H"). For i.i.d. values on a
known range ``[a, b]`` (rescaled to ``[0, 1]``), the capital of a gambler who bets that the mean
lies below (above) ``m``,

    K+_n(m) = prod_i (1 + lambda+_i(m) (x_i - m)),   K-_n(m) = prod_i (1 - lambda-_i(m) (x_i - m)),

is a nonnegative martingale with expectation 1 when ``m`` is the true mean, so by Markov's
inequality ``P(K+_n(mu) >= 1 / alpha) <= alpha`` whatever the distribution on the range. The
one-sided 1 - alpha lower bound is the smallest ``m`` the gambler has not refuted,
``inf {m : K+_n(m) < 1 / alpha}``; the upper bound likewise from ``K-``. The two at alpha / 2
each are the paper's two-sided hedged interval with theta = 1/2.

The bets are predictable (they use only the values before ``x_i``):
``lambda_i = sqrt(2 log(2 / alpha) / (n sigma2_{i-1}))`` (the paper's fixed-n PrPl bet), with the
running estimates ``mu_i = (1/2 + sum_{j<=i} x_j) / (i + 1)`` and
``sigma2_i = (1/4 + sum_{j<=i} (x_j - mu_j)^2) / (i + 1)``, truncated at ``c / m`` (betting up) and
``c / (1 - m)`` (betting down) with ``c = 3/4`` so that the capital stays positive. Each factor is
monotone in ``m`` (decreasing for ``K+``, increasing for ``K-``), so each bound is found by
bisection. The bounds depend on the order of the values (seeds are taken in seed order, an order
that does not depend on their values); they are valid at the fixed ``n`` they were computed for.

Ties need no special case: ten values all at the top of the range give a lower bound of
0.627 of the range (``a + 0.627 (b - a)``), below the exact worst case ``a + (b - a) 0.025^(1/n)``
(0.692), never a zero-width interval.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TRUNCATION", "betting_bounds", "capital", "betting_p_value", "one_sided_bound"]

#: ``c`` of the truncated bets (the paper's 1/2 or 3/4; 3/4 here).
TRUNCATION = 0.75
_BISECTIONS = 48


def _bets(x: np.ndarray, alpha: float) -> np.ndarray:
    """The predictable plug-in bets lambda_i (before truncation), over the last axis of ``x`` in [0, 1]."""
    n = x.shape[-1]
    i = np.arange(1, n + 1)
    mu = (0.5 + np.cumsum(x, axis=-1)) / (i + 1)
    sigma2 = (0.25 + np.cumsum((x - mu) ** 2, axis=-1)) / (i + 1)
    previous = np.concatenate([np.full(x.shape[:-1] + (1,), 0.25), sigma2[..., :-1]], axis=-1)
    return np.sqrt(2 * np.log(2 / alpha) / (n * previous))


def capital(x: np.ndarray, m: np.ndarray, alpha: float, up: bool) -> np.ndarray:
    """log K+_n(m) (``up``: betting that the mean is above ``m``) or log K-_n(m), values ``x`` in
    [0, 1] over the last axis, ``m`` of the leading shape (or a scalar)."""
    x = np.asarray(x, dtype=float)
    m = np.asarray(m, dtype=float)[..., None]
    lam0 = _bets(x, alpha)
    with np.errstate(divide="ignore"):
        cap = TRUNCATION / (m if up else 1 - m)
    lam = np.minimum(lam0, cap)
    factor = 1 + lam * (x - m) if up else 1 - lam * (x - m)
    return np.sum(np.log(np.maximum(factor, 1e-300)), axis=-1)


def _one_sided(x: np.ndarray, cap: float, above: bool, alpha: float):
    """(log K(d), the values' largest distance from the cap) of the one-sided gambler: ``d`` the
    candidate mean's distance from the cap (H0: the mean is at least d from it)."""
    x = np.asarray(x, dtype=float)
    s = 1.0 if above else -1.0
    y = s * (cap - x)  # >= 0: the distance below (above) the cap
    if np.any(y < -1e-9):
        raise ValueError(f"values past the one-sided range's cap {cap:g}")
    y = np.maximum(y, 0.0)
    n = y.shape[-1]
    i = np.arange(1, n + 1)
    prior = 0.25 * y[..., :1] ** 2 + 1.0
    mu = np.cumsum(y, axis=-1) / i
    sigma2 = (prior + np.cumsum((y - mu) ** 2, axis=-1)) / (i + 1)
    previous = np.concatenate([prior, sigma2[..., :-1]], axis=-1)
    lam0 = np.sqrt(2 * np.log(2 / alpha) / (n * previous))

    def log_k(d):
        d = np.maximum(np.asarray(d, dtype=float), 1e-12)[..., None]
        lam = np.minimum(lam0, TRUNCATION / d)
        return np.sum(np.log(np.maximum(1 + lam * (y - d), 1e-300)), axis=-1)

    return log_k, y.max(axis=-1)


def one_sided_bound(x: np.ndarray, cap: float, above: bool, alpha: float = 0.05) -> np.ndarray:
    """The one-sided ``alpha / 2`` bound of the mean of values bounded on one side only, by ``cap``
    (``above``: x <= cap, the upper bound of the mean; else x >= cap, the lower bound). The gambler
    bets only that the mean lies nearer the cap than ``m``, where the values cannot pass the cap,
    so the capital ``prod (1 + lambda_i (|cap - x_i| - |cap - m|))`` stays positive with bets up to
    ``c / |cap - m|``, and is a nonnegative martingale under mean m whatever the open tail. The
    bets are the PrPl bets on the running variance in the values' own units (prior
    (first distance)^2 / 4 + 1, weight 1): any predictable bet keeps the bound valid, these make
    it tight."""
    log_k, top = _one_sided(x, cap, above, alpha)
    level = np.log(2 / alpha)
    lo, hi = np.full(np.shape(top), 1e-12), np.maximum(top, 1e-12)
    refuted = log_k(lo) >= level  # log K falls with d: the bound is the largest d refuted
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        yes = log_k(mid) >= level
        lo, hi = np.where(yes, mid, lo), np.where(yes, hi, mid)
    d = np.where(refuted, lo, 0.0)
    return cap - (1.0 if above else -1.0) * d


def betting_bounds(x: np.ndarray, low: float, high: float, alpha: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds of the mean of values on ``[low, high]`` (over the last axis; the leading
    axes are independent samples), each one-sided at ``alpha / 2``: together a 1 - alpha interval.
    A range open on one side (``low = -inf`` or ``high = inf``) bounds the mean on the other side
    only (:func:`one_sided_bound`); the open side's bound is infinite. A value outside the range is
    an error: the bound holds only on it."""
    x = np.asarray(x, dtype=float)
    if not high > low:
        raise ValueError(f"the range must have high > low, got [{low}, {high}]")
    if np.any(x < low - 1e-9) or np.any(x > high + 1e-9):
        raise ValueError(f"values outside the betting interval's range [{low:g}, {high:g}]: "
                         f"{x[(x < low - 1e-9) | (x > high + 1e-9)][:3]}")
    if not (np.isfinite(low) and np.isfinite(high)):
        if not (np.isfinite(low) or np.isfinite(high)):
            raise ValueError("the betting interval needs at least one finite end of the range")
        shape = x.shape[:-1]
        if np.isfinite(high):
            return np.full(shape, -np.inf), one_sided_bound(x, high, above=True, alpha=alpha)
        return one_sided_bound(x, low, above=False, alpha=alpha), np.full(shape, np.inf)
    z = np.clip((x - low) / (high - low), 0.0, 1.0)
    level = np.log(2 / alpha)  # each side at alpha / 2
    shape = z.shape[:-1]
    # lower bound: K+ falls with m (and K+(1) <= 1): the crossing of log K+ = level in [0, 1]
    lo, hi = np.zeros(shape), np.ones(shape)
    refuted = capital(z, lo, alpha, up=True) >= level  # at m = 0 (else the bound is 0)
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        above = capital(z, mid, alpha, up=True) >= level
        lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
    lower = np.where(refuted, hi, 0.0)
    # upper bound: K- rises with m (and K-(0) <= 1): the crossing in [0, 1]
    lo, hi = np.zeros(shape), np.ones(shape)
    refuted = capital(z, hi, alpha, up=False) >= level
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        above = capital(z, mid, alpha, up=False) >= level
        lo, hi = np.where(above, lo, mid), np.where(above, mid, hi)
    upper = np.where(refuted, lo, 1.0)
    return low + (high - low) * lower, low + (high - low) * upper


def betting_p_value(x: np.ndarray, low: float, high: float, threshold: float, side: str,
                    alpha: float = 0.05) -> np.ndarray:
    """The one-sided p-value of "the mean is at or beyond ``threshold`` on the other side of
    ``side``": 1 / K at the threshold (Markov; capped at 1), with the bets of the ``alpha``
    interval, so that p <= alpha / 2 exactly when the interval's claimed end clears the threshold."""
    x = np.asarray(x, dtype=float)
    if side not in (">", "<"):
        raise ValueError(f"side must be '<' or '>', got {side!r}")
    if not (np.isfinite(low) and np.isfinite(high)):  # one-sided: only towards the finite end
        cap, above = (high, True) if np.isfinite(high) else (low, False)
        if (side == "<") != above:
            return np.ones(x.shape[:-1])  # the open side cannot be bounded: no test
        log_k, _ = _one_sided(x, cap, above, alpha)
        gap = abs(cap - threshold)
        return np.minimum(1.0, np.exp(-log_k(np.full(x.shape[:-1], gap)))) if gap > 0 else np.ones(x.shape[:-1])
    z = np.clip((x - low) / (high - low), 0.0, 1.0)
    m = np.clip((threshold - low) / (high - low), 0.0, 1.0)
    log_k = capital(z, np.broadcast_to(m, z.shape[:-1]), alpha, up=side == ">")
    return np.minimum(1.0, np.exp(-log_k))
