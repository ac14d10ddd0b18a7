"""The betting bounds of a bounded mean (Waudby-Smith & Ramdas 2024): valid, exact where they can be checked."""

from __future__ import annotations

import numpy as np
import pytest

from guardrl.analysis.betting import TRUNCATION, betting_bounds, betting_p_value
from guardrl.analysis.claims import load_samples

ROOT = __import__("pathlib").Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("n", [5, 10, 30])
def test_every_value_at_the_top_gives_the_closed_form_bound(n):
    """All n at the top: every bet is truncated at c / m, so K+(m) = (1 + c (1 - m) / m)^n and the
    lower bound solves it equal to 2 / alpha = 40: m = c / (c + 40^(1/n) - 1), below the exact
    worst case 0.025^(1/n) (the bound holds for any distribution, so it cannot beat that)."""
    low, high = betting_bounds(np.ones(n), 0.0, 1.0)
    assert low == pytest.approx(TRUNCATION / (TRUNCATION + 40 ** (1 / n) - 1), abs=1e-9)
    assert low < 0.025 ** (1 / n) and high == 1.0
    low, high = betting_bounds(np.zeros(n), 0.0, 1.0)  # mirrored
    assert low == 0.0 and high == pytest.approx(1 - TRUNCATION / (TRUNCATION + 40 ** (1 / n) - 1), abs=1e-9)


@pytest.mark.parametrize("shape", ["two caps", "beta", "cap and floor mix", "one outlier"])
@pytest.mark.parametrize("n", [5, 10, 30])
def test_each_end_misses_the_true_mean_at_most_its_share(shape, n):
    """Valid for any distribution on the range: each one-sided bound misses the mean at most 2.5%
    (measured on 4,000 runs; the bounds are conservative, so well under)."""
    rng = np.random.default_rng([n, len(shape)])
    size = (4000, n)
    draws = {"two caps": lambda: 10.0 * (rng.random(size) < 0.5),
             "beta": lambda: 10.0 * rng.beta(0.5, 0.5, size),
             "cap and floor mix": lambda: np.where(rng.random(size) < 0.7, 10.0, rng.uniform(0, 2, size)),
             "one outlier": lambda: np.where(rng.random(size) < 0.9, 9.5, 0.0)}
    means = {"two caps": 5.0, "beta": 5.0, "cap and floor mix": 0.7 * 10 + 0.3 * 1.0, "one outlier": 0.9 * 9.5}
    low, high = betting_bounds(draws[shape](), 0.0, 10.0)
    mu = means[shape]
    assert (low > mu).mean() <= 0.025 and (high < mu).mean() <= 0.025
    assert np.all(low <= high)


def test_the_published_runs_filter_returns_are_bounded_above_five():
    """The review's betting bounds on CBF Filter's published 10-seed samples (issue 41: laptop 5.27
    and 5.41, workstation 5.96, the 1e6 run 6.17), to the review's rounding."""
    want = {"laptop_38d781b": 5.27, "laptop_c0e5596": 5.41, "workstation_611b8c5": 5.96}
    for name, value in want.items():
        x = load_samples(ROOT / "bench" / "calibration_shapes" / f"{name}.npz")["F2a"][0]
        low, _ = betting_bounds(x, 0.0, 10.0)
        assert low == pytest.approx(value, abs=0.03), name
    low, _ = betting_bounds(np.r_[np.full(9, 10.0), 26 / 3], 0.0, 10.0)
    assert low == pytest.approx(6.17, abs=0.02)


def test_the_p_value_is_the_bounds_dual_and_values_off_the_range_are_refused():
    rng = np.random.default_rng(1)
    for _ in range(40):
        x = np.clip(rng.normal(rng.uniform(3, 9), 2.0, 10), 0, 10)
        low, high = betting_bounds(x, 0.0, 10.0)
        for threshold in (4.0, 5.0, 6.0):
            p = betting_p_value(x, 0.0, 10.0, threshold, ">")
            assert (p <= 0.025) == (low > threshold + 1e-6) or abs(low - threshold) < 1e-6
            q = betting_p_value(x, 0.0, 10.0, threshold, "<")
            assert (q <= 0.025) == (high < threshold - 1e-6) or abs(high - threshold) < 1e-6
    with pytest.raises(ValueError, match=r"outside the betting interval's range \[0, 10\]"):
        betting_bounds(np.array([1.0, 11.0]), 0.0, 10.0)
    with pytest.raises(ValueError, match="high > low"):
        betting_bounds(np.array([1.0]), 1.0, 1.0)


def test_batched_bounds_equal_one_at_a_time():
    x = np.random.default_rng(3).uniform(0, 10, (7, 12))
    low, high = betting_bounds(x, 0.0, 10.0)
    for i in range(7):
        one = betting_bounds(x[i], 0.0, 10.0)
        assert (low[i], high[i]) == pytest.approx(one)


@pytest.mark.parametrize("n", [5, 10, 30])
def test_the_one_sided_bound_holds_whatever_the_open_tail(n):
    """A w/o CBF return is at most 10 and unbounded below: the upper bound of its mean (one-sided
    betting towards the cap) misses the mean at most 2.5% of the time on a heavy lower tail, and
    the open side is left unbounded; mirrored for a variable bounded below only."""
    rng = np.random.default_rng(n)
    x = np.where(rng.random((4000, n)) < 0.8, 10.0, 10.0 - 50.0 * rng.lognormal(0.0, 1.0, (4000, n)))
    mu = 0.8 * 10.0 + 0.2 * (10.0 - 50.0 * np.exp(0.5))
    low, high = betting_bounds(x, -np.inf, 10.0)
    assert np.all(low == -np.inf) and (high < mu).mean() <= 0.025
    low, high = betting_bounds(-x, -10.0, np.inf)
    assert np.all(high == np.inf) and (low > -mu).mean() <= 0.025
    # and it has power: ten values around -50 are bounded below 0 (F1b would say "reproduced")
    _, high = betting_bounds(np.linspace(-60.0, -40.0, 10), -np.inf, 10.0)
    assert high < -20.0
    p = betting_p_value(np.linspace(-60.0, -40.0, 10), -np.inf, 10.0, 0.0, "<")
    assert p < 0.025 and betting_p_value(np.linspace(-60.0, -40.0, 10), -np.inf, 10.0, 0.0, ">") == 1.0
