"""The calibration's declared populations: each at its rule's boundary, inside its range, and the families declared."""

from __future__ import annotations

import numpy as np
import pytest

from guardrl.analysis.claims import CLAIMS, estimate
from guardrl.analysis.populations import CAP, TYPES, declared, reference, statistic_type

BY_ID = {c.id: c for c in CLAIMS}


@pytest.mark.parametrize("cid", sorted(TYPES))
def test_every_declared_population_sits_at_the_threshold_and_inside_the_range(cid):
    claim = BY_ID[cid]
    pops = declared(claim)
    assert len(pops) >= (3 if cid != "F7" else 1), cid  # F7's boundary (a share of 0) is all zeros
    for pop in pops:
        drawn = pop.draw(np.random.default_rng(0), (1, 200_000))
        value = estimate(claim.kind, tuple(d[0] for d in drawn))
        tol = 0.02 * max(1.0, abs(claim.threshold)) if statistic_type(claim) != "share" else 5e-4
        if statistic_type(claim) == "capped":
            tol = 1.0  # the w/o CBF returns spread over tens of units
        assert value == pytest.approx(claim.threshold, abs=tol), (cid, pop.name)
        for d in drawn:
            kind = statistic_type(claim)
            if kind == "bounded":
                assert d.min() >= 0.0 and d.max() <= 10.0, (cid, pop.name)
            elif kind == "capped":  # a w/o CBF return never exceeds the goal's reward
                assert d.max() <= CAP + 1e-9, (cid, pop.name)
            elif kind == "share":
                assert d.min() >= 0.0, (cid, pop.name)
            elif kind == "fraction":
                assert d.min() > 0.0 and d.max() <= 1.0, (cid, pop.name)


def test_the_families_the_issue_declares_are_there():
    names = {cid: {p.name for p in declared(BY_ID[cid])} for cid in ("F2a", "F4b", "F5")}
    assert {"10% failing (mixture)", "40% failing (mixture)", "caps only {0, 10}"} <= names["F2a"]
    assert {"80% at the cap, rest colliding", "10% failing (mixture)", "near-normal below the cap"} <= names["F4b"]
    assert {"lognormal cv=1", "lognormal cv=2", "20% at 0, rest gamma cv=1", "gamma cv=1"} <= names["F5"]
    # the issue's F4b boundary: 80% at 10, the rest colliding near -15
    pop = next(p for p in declared(BY_ID["F4b"]) if p.name == "80% at the cap, rest colliding")
    (x,) = pop.draw(np.random.default_rng(1), (1, 100_000))
    assert np.mean(x[0] == 10.0) == pytest.approx(0.8, abs=0.01)
    assert np.mean(x[0][x[0] < 10.0]) == pytest.approx(-15.0, abs=0.2)


def test_a_reference_run_is_moved_to_the_threshold_keeping_its_ties():
    x = np.r_[np.full(9, 10.0), 26 / 3]  # the 1e6 run's CBF Filter
    pop = reference(BY_ID["F2a"], (x,), "t1m")
    (drawn,) = pop.draw(np.random.default_rng(2), (1, 50_000))
    assert drawn.max() <= 10.0 and drawn.mean() == pytest.approx(5.0, abs=0.05)
    assert len(np.unique(drawn)) == 2  # still nine tied seeds and one other
