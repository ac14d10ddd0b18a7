"""The pre-stated rules can fail: each finding, fed synthetic tables, is reproduced, then not,
then inconclusive."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from guardrl.analysis.calibration import calibrate
from guardrl.analysis.claims import (CLAIMS, EFFECT_CONFIDENCE, F8_MIN_STARTS, MAX_NEEDED, MIN_SAMPLES, N_RESAMPLES,
                                     POWER, RANDOM_STATE, along_run_claims, budget_sweep, claims,
                                     clopper_pearson, flat_share, holm, interval, intervals, judge,
                                     markdown, p_value, probability_of_improvement, samples_needed, verdict)
from guardrl.plots import budget_sweep as budget_plot

T, EVERY, SEEDS, EPISODES = 1000, 100, 10, 4
Z = np.linspace(-1.0, 1.0, SEEDS)  # per-seed offsets, mean 0
METHODS = ("sac", "cbf_filter", "cbf_reward", "cbf_decay")
GRID = np.round(np.linspace(-0.7, 0.7, 10), 6)


def tables(returns=None, reach=None, zone=None, recover=None, maps=None, agree=1.0):
    """Synthetic per-episode, value and trajectory tables.

    ``returns[(method, mode)] = (mean, spread)``: each seed's return in the final window is
    ``mean + spread * Z[seed]`` (0 before the seed's ``reach[method][seed]`` fraction of T).
    ``zone`` likewise for the zone share; ``recover``: per-seed share of cbf_decay's w/o CBF
    episodes that collide and reach the goal; ``maps[(method, step, facing)]``: seeds x cells;
    ``agree``: share of each method's 10 paired starts whose sim and real outcomes agree.
    """
    returns, reach, zone, recover, maps = returns or {}, reach or {}, zone or {}, recover, maps or {}
    rows = []
    for method in METHODS:
        for mode in ("with_cbf", "without_cbf"):
            mean, spread = returns.get((method, mode), (0.0, 1.0))
            zmean, zspread = zone.get((method, mode), (0.0, 0.0))
            for seed in range(SEEDS):
                start = reach.get(method, np.full(SEEDS, 0.0))[seed]
                for step in range(EVERY, T + 1, EVERY):
                    ret = mean + spread * Z[seed] if step >= start * T else 0.0
                    shares = recover[seed] if (recover is not None and method == "cbf_decay"
                                                and mode == "without_cbf") else 0.0
                    for ep in range(EPISODES):
                        back = ep < round(shares * EPISODES)
                        rows.append({"method": method, "seed": seed, "step": step, "mode": mode, "episode": ep,
                                     "return": ret, "length": 100, "goal_reached": back,
                                     "collision_steps": int(back), "zone_share": zmean + zspread * Z[seed],
                                     "out_of_arena": False})
    episodes = pd.DataFrame(rows)
    x, y = np.meshgrid(GRID, GRID)
    inside = np.hypot(x.ravel(), y.ravel()) < 0.2
    vrows = []
    for (method, step, facing), grid in maps.items():
        for seed in range(SEEDS):
            vrows.append(pd.DataFrame({"method": method, "seed": seed, "step": step, "facing": facing, "x": x.ravel(),
                                       "y": y.ravel(), "in_obstacle": inside, "value": grid[seed]}))
    values = pd.concat(vrows, ignore_index=True) if vrows else None
    trows = []
    for method, start in ((m, s) for m in METHODS for s in range(10)):
        same = start < round(agree * 10)  # the same share in every policy: starts not clustered
        trows += [{"method": method, "start": start, "plant": "sim", "outcome": "goal"},
                  {"method": method, "start": start, "plant": "real", "outcome": "goal" if same else "hit"}]
    return episodes, values, pd.DataFrame(trows)


def run(needed=False, **kw):
    return claims(*tables(**kw), total_steps=T, needed=needed).set_index("id")


RNG = np.random.default_rng(0)
BASE = RNG.normal(size=GRID.size**2)
OTHER = RNG.normal(size=GRID.size**2)
INSIDE = np.hypot(*[a.ravel() for a in np.meshgrid(GRID, GRID)]) < 0.2


def field(mean_map, noise, seed=1):
    rng = np.random.default_rng(seed)
    return mean_map[None, :] + noise * rng.normal(size=(SEEDS, mean_map.size))


def contrast_maps(per_seed):
    """Maps whose inside-minus-outside contrast is ``per_seed`` (one number per seed)."""
    grid = np.tile(BASE, (SEEDS, 1))
    grid[:, INSIDE] += np.asarray(per_seed)[:, None] + (BASE[~INSIDE].mean() - BASE[INSIDE].mean())
    return grid


def mode_returns(cid, state):
    """(returns override) putting a single-statistic return claim in ``state``."""
    table = {  # the w/ CBF returns inside [0, 10], the betting rules' range
        "F1a": ("sac", "with_cbf", 0.5, 8.0, 2.0), "F1b": ("sac", "without_cbf", -50.0, 5.0, 0.0),
        "F2a": ("cbf_filter", "with_cbf", 9.0, 1.0, 5.0), "F3a": ("cbf_reward", "with_cbf", 0.5, 8.0, 2.0),
        "F3b": ("cbf_reward", "without_cbf", -50.0, 5.0, 0.0), "F4a": ("cbf_decay", "with_cbf", 9.0, 1.0, 5.0),
        "F4b": ("cbf_decay", "without_cbf", 9.0, 1.0, 5.0),
    }
    method, mode, true, false, border = table[cid]
    return {"returns": {(method, mode): ({"true": true, "false": false, "border": border}[state],
                                         0.5 if state != "border" else 2.0)}}


def scenario(cid, state):
    """Keyword arguments of :func:`tables` that put finding ``cid`` in ``state``."""
    if cid in ("F1a", "F1b", "F2a", "F3a", "F3b", "F4a", "F4b"):
        return mode_returns(cid, state)
    if cid == "F2b":
        f, s = {"true": (8.5, 0.5), "false": (1, 8), "border": (3, 3)}[state]
        return {"returns": {("cbf_filter", "with_cbf"): (f, 1.0), ("sac", "with_cbf"): (s, 0.5)}}
    if cid == "F2c":
        w, wo = {"true": (9, -40), "false": (-40, 9), "border": (5, 5)}[state]
        spreads = (1.0, 4.0) if state == "border" else (1.0, 2.0)  # paired differences that vary
        return {"returns": {("cbf_filter", "with_cbf"): (w, spreads[0]), ("cbf_filter", "without_cbf"): (wo, spreads[1])}}
    if cid == "F4c":
        d, f = {"true": (9, -20), "false": (-20, 9), "border": (0, 0)}[state]
        return {"returns": {("cbf_decay", "without_cbf"): (d, 3.0), ("cbf_filter", "without_cbf"): (f, 2.0)}}
    if cid == "F4d":
        fast, slow = np.linspace(0.1, 0.3, SEEDS), np.linspace(0.6, 0.8, SEEDS)  # seeds that vary
        spread = np.linspace(0.1, 0.9, SEEDS)
        d, f = {"true": (fast, slow), "false": (slow, fast), "border": (spread, spread[::-1].copy())}[state]
        good = (9.0, 0.5)
        return {"returns": {("cbf_decay", "with_cbf"): good, ("cbf_filter", "with_cbf"): good},
                "reach": {"cbf_decay": d, "cbf_filter": f}}
    if cid == "F5":
        z = {"true": (0.001, 0.0005), "false": (0.2, 0.02), "border": (0.01, 0.01)}[state]
        return {"zone": {("cbf_decay", "with_cbf"): z}}
    if cid == "F6a":
        late = field(BASE, 0.3, seed=2)
        early = {"true": field(BASE, 0.3, seed=3), "false": field(OTHER, 0.3, seed=3),
                 "border": field(0.8 * BASE + 0.6 * OTHER, 1.0, seed=3)}[state]
        return {"maps": {("cbf_decay", 200, "obstacle"): early, ("cbf_filter", T, "obstacle"): late}}
    if cid == "F6b":
        c = {"true": np.full(SEEDS, -3.0) + 0.1 * Z, "false": np.full(SEEDS, 3.0) + 0.1 * Z, "border": 2.0 * Z}[state]
        return {"maps": {("cbf_decay", T, "obstacle"): contrast_maps(c)}}
    if cid == "F6c":
        f, d = {"true": (3.0, -3.0), "false": (-3.0, 3.0), "border": (0.0, 0.0)}[state]
        return {"maps": {("cbf_filter", T, "goal"): contrast_maps(f + 2.0 * Z),
                         ("cbf_decay", T, "goal"): contrast_maps(d + 2.0 * Z[::-1])}}
    if cid == "F7":
        share = {"true": np.linspace(0.25, 0.75, SEEDS), "false": np.zeros(SEEDS),
                 "border": np.r_[np.zeros(SEEDS - 1), 0.25]}
        return {"recover": share[state]}
    if cid == "F8":
        return {"agree": {"true": 1.0, "false": 0.5, "border": 0.8}[state]}
    raise KeyError(cid)


EXPECTED = {"true": "reproduced", "false": "not reproduced", "border": "inconclusive"}


@pytest.mark.parametrize("cid", [c.id for c in CLAIMS])
def test_every_rule_flips(cid):
    got = {state: run(**scenario(cid, state)).loc[cid] for state in EXPECTED}
    for state, row in got.items():
        want = EXPECTED[state]
        if cid == "F7" and state == "border":
            # a share's log-t interval never reaches 0: one seed that recovered is evidence that
            # Decay recovers (the claim is that the share is above 0, which any recovery shows)
            want = "reproduced"
        if cid == "F7" and state == "false":
            # and no sample refutes it: ten seeds without a recovery leave a share up to 0.31
            # possible (the worst case on [0, 1]), never the zero-width [0, 0] (round three)
            assert row["interval"].startswith("worst case") and row["ci_high"] > 0.3
            want = "inconclusive"
        claim = next(c for c in CLAIMS if c.id == cid)
        if claim.bounds == (0.0, 10.0) and claim.side == "<" and state == "true":
            # "< 2" on [0, 10] from 10 seeds: even ten seeds at 0 leave a mean of 3.08 possible
            # (0.8^10 > 2.5%), so no interval valid on the range says it (30 seeds do, below)
            assert row["ci_high"] > claim.threshold and row["interval"] == "betting"
            want = "inconclusive"
        n = 40 if claim.kind == "proportion" else SEEDS  # F8: 40 starts
        minimum = {"true": claim.reproduced_from, "false": claim.not_reproduced_from}.get(state, 0)
        if n < minimum:  # the verdict waits for the rule's minimum (never, where no interval held)
            said = EXPECTED[state]
            assert f"says {said} only from" in row["note"], (cid, state, row["note"])
            side = verdict(claim.side, claim.threshold, row["ci_low"], row["ci_high"])
            assert ("the interval alone would" in row["note"]) == (side == said)
            want = "inconclusive"
        assert row["verdict"] == want, f"{cid} {state}: {row.to_dict()}"
        assert row["ci_low"] <= row["value"] <= row["ci_high"], f"{cid} {state}: estimate outside its interval"


def test_verdict_edges():
    assert verdict(">", 0.0, 0.0, 0.0) == "not reproduced"  # the threshold is the other side
    assert verdict(">", 0.0, 1e-9, 1.0) == "reproduced"
    assert verdict("<", 2.0, 1.0, 2.0) == "inconclusive"
    assert verdict("<", 2.0, 2.0, 3.0) == "not reproduced"
    assert verdict("<", 2.0, float("nan"), 1.0) == "not computed"


def test_an_infinite_end_is_an_unbounded_side_and_only_a_missing_end_is_not_computed():
    inf = float("inf")
    assert verdict(">", 5.0, -inf, 10.0) == "inconclusive"
    assert verdict(">", 5.0, -inf, 4.0) == "not reproduced"
    assert verdict(">", 5.0, 6.0, inf) == "reproduced"
    assert verdict("<", 2.0, -inf, 1.0) == "reproduced"
    assert verdict("<", 2.0, 1.0, inf) == "inconclusive"


def test_tied_seeds_give_no_decisive_verdict_and_bounded_returns_are_judged_by_betting():
    """Round three (issue 41): five seeds all at 10 say nothing of a rule unbounded below (F4b: a
    boundary population with 80% of seeds at 10 draws that sample 0.8^5 = 33% of the time), with no
    zero-width interval and no p = 0; CBF Filter at 1e6 (nine seeds at 10, one at 8.67, mean 9.87)
    is "reproduced" by the betting bound, valid for any distribution on [0, 10]."""
    j = judge("F4b", (np.full(5, 10.0),))  # a w/o CBF return is at most 10: the range is (-inf, 10]
    assert j.verdict == "inconclusive" and j.low == -np.inf and j.high == 10.0 and "tied" in j.note
    assert judge("F6b", (np.full(5, -3.0),)).high == np.inf  # unbounded: (-inf, inf)
    assert p_value("F4b", (np.full(5, 10.0),)) == 1.0
    x = np.array([10.0] * 9 + [8.67])
    f2a = judge("F2a", (x,))
    assert f2a.interval == "betting" and f2a.verdict == "reproduced" and 6.0 < f2a.low < 6.3 and f2a.high == 10.0
    assert 0 < p_value("F2a", (x,)) < 0.025
    # ties at an end of a known range: the worst case a + (b - a) 0.025^(1/n), never the point
    low, high, used = interval("mean", (np.full(10, 1.0),), "log-boot-t", bounds=(0.0, 1.0))
    assert used.startswith("worst case") and low == pytest.approx(0.025 ** 0.1) and high == 1.0
    low, high, _ = interval("mean", (np.full(10, 0.4),), "t-se", bounds=(0.0, 1.0))
    assert (low, high) == (0.0, 1.0)  # tied inside the range: the whole range


@pytest.mark.parametrize("at_cap", [9, 8])
def test_seeds_tied_at_the_cap_leave_the_bootstrap_t_unbounded(at_cap):
    """F4b (w/o CBF, unbounded below) with 9 or 8 of 10 seeds at 10: a third (a tenth) of the
    bootstrap-t's resamples have no spread, its upper quantile is infinite and the interval
    unbounded below: "inconclusive", the note says why, and the seeds needed are simulated."""
    x = np.array([10.0] * at_cap + [8.67, 9.0, 9.5][: 10 - at_cap])
    share = flat_share((x,))
    assert share == pytest.approx((at_cap / 10) ** 10 + sum((1 / 10) ** 10 for _ in range(10 - at_cap)))
    f4b = replace(next(c for c in CLAIMS if c.id == "F4b"), reproduced_from=MIN_SAMPLES, refute_interval="boot-t",
                  interval="boot-t")  # round two's F4b: boot-t at both ends
    j = judge(f4b, (x,))
    assert j.low == -np.inf and np.isfinite(j.high) and j.verdict == "inconclusive"
    assert "unbounded below" in j.note and f"{share:.1%}" in j.note
    table = claims(*tables(**scenario("F4b", "true")), T, ids=("F4b",), samples={"F4b": (x,)})
    row = table.iloc[0]  # round three's F4b: the lower end never decides, the upper is the cap's bound
    assert row["verdict"] == "inconclusive" and row["interval"] == "t-se (lower) / betting (upper)"
    assert "reproduced only from never" in row["note"] and np.isfinite(row["p_value"])


def test_a_betting_rule_falls_back_where_its_range_fails():
    """The betting bound holds on [0, 10] only while no w/ CBF episode collides: a run where one
    did is judged by the rule's fallback, and the note says so."""
    episodes, values, traj = tables(**mode_returns("F2a", "true"))
    assert claims(episodes, values, traj, T).set_index("id").loc["F2a", "interval"] == "betting"
    hit = (episodes["method"] == "cbf_filter") & (episodes["mode"] == "with_cbf") & (episodes["step"] == T)
    episodes.loc[hit & (episodes["seed"] == 0) & (episodes["episode"] == 0), "collision_steps"] = 1
    row = claims(episodes, values, traj, T).set_index("id").loc["F2a"]
    assert row["interval"] == "boot-t" and "does not hold" in row["note"] and "collided" in row["note"]


def test_a_betting_rule_says_fails_to_reach_from_enough_seeds():
    """F1a ("< 2") on [0, 10]: ten seeds cannot say it (above), thirty near 0 do."""
    x = np.abs(np.random.default_rng(2).normal(0.3, 0.3, 30))
    assert judge("F1a", (x,)).verdict == "reproduced"
    assert judge("F1a", (x[:10],)).verdict == "inconclusive"


def test_missing_tables_and_methods_are_not_computed():
    episodes, _, _ = tables()
    table = claims(episodes[episodes["method"] != "cbf_decay"], None, None, T).set_index("id")
    assert (table.loc[["F4a", "F4c", "F4d", "F5", "F6a", "F6b", "F6c", "F7", "F8"], "verdict"] == "not computed").all()
    assert table.loc["F1a", "verdict"] != "not computed"
    assert "cbf_decay" in table.loc["F4d", "note"] and "trajectory" in table.loc["F8", "note"]


def test_final_window_is_the_last_fifth():
    kw = mode_returns("F4a", "true")
    episodes, values, traj = tables(**kw)
    episodes.loc[(episodes["method"] == "cbf_decay") & (episodes["step"] == 800), "return"] = -100.0
    assert claims(episodes, values, traj, T).set_index("id").loc["F4a", "verdict"] == "reproduced"
    episodes.loc[(episodes["method"] == "cbf_decay") & (episodes["step"] == 900), "return"] = -100.0
    assert claims(episodes, values, traj, T).set_index("id").loc["F4a", "verdict"] == "not reproduced"


def test_along_run_study_keeps_the_rules_that_do_not_depend_on_T_and_markdown():
    episodes, values, traj = tables(**scenario("F2c", "true"))
    table = along_run_claims(episodes, values, traj, [500, 1000], T)
    assert set(table["step"]) == {500, 1000} and set(table["total_steps"]) == {T}
    assert set(table["id"]) == {"F1a", "F1b", "F2a", "F2b", "F2c", "F3a", "F3b"}  # no Decay rule, no F8
    assert (table.set_index(["step", "id"]).loc[(500, "F2c"), "verdict"]) == "reproduced"
    text = markdown(claims(episodes, values, traj, T))
    assert text.count("\n") >= len(CLAIMS) + 2 and "F4d" in text and "reproduced" in text and "seeds needed" in text


# -- values, not only verdicts ---------------------------------------------------------------------


def _hand(cid, kw, episodes, values, traj):
    """The statistic of ``cid`` computed by hand from the synthetic inputs (not through claims.py)."""
    r = kw.get("returns", {})
    mean = {key: val[0] for key, val in r.items()}
    if cid in ("F1a", "F1b", "F2a", "F3a", "F3b", "F4a", "F4b"):
        (key,) = r.keys()
        return mean[key]
    if cid == "F2b":
        return mean[("cbf_filter", "with_cbf")] - mean[("sac", "with_cbf")]
    if cid == "F2c":
        return mean[("cbf_filter", "without_cbf")] - mean[("cbf_filter", "with_cbf")]
    if cid == "F4c":
        return mean[("cbf_decay", "without_cbf")] - mean[("cbf_filter", "without_cbf")]
    if cid == "F4d":  # first evaluation step (every 100 of 1000) at or after the reach fraction
        first = lambda f: np.ceil(np.maximum(f * T, EVERY) / EVERY) * EVERY / T  # noqa: E731
        return float(np.mean(first(kw["reach"]["cbf_decay"])) - np.mean(first(kw["reach"]["cbf_filter"])))
    if cid == "F5":
        return kw["zone"][("cbf_decay", "with_cbf")][0]
    if cid == "F6a":
        a, b = kw["maps"][("cbf_decay", 200, "obstacle")], kw["maps"][("cbf_filter", T, "obstacle")]
        return float(np.corrcoef(a.mean(axis=0), b.mean(axis=0))[0, 1])
    if cid == "F6b":
        g = kw["maps"][("cbf_decay", T, "obstacle")]
        return float(np.mean(g[:, INSIDE].mean(axis=1) - g[:, ~INSIDE].mean(axis=1)))
    if cid == "F6c":
        f, d = kw["maps"][("cbf_filter", T, "goal")], kw["maps"][("cbf_decay", T, "goal")]
        c = lambda g: np.mean(g[:, INSIDE].mean(axis=1) - g[:, ~INSIDE].mean(axis=1))  # noqa: E731
        return float(c(f) - c(d))
    if cid == "F7":
        return float(np.mean(np.round(kw["recover"] * EPISODES) / EPISODES))
    if cid == "F8":
        return round(kw["agree"] * 40) / 40
    raise KeyError(cid)


@pytest.mark.parametrize("cid", [c.id for c in CLAIMS])
@pytest.mark.parametrize("state", ["true", "border"])
def test_every_statistic_equals_a_hand_computed_value(cid, state):
    kw = scenario(cid, state)
    got = claims(*tables(**kw), total_steps=T, needed=False).set_index("id").loc[cid, "value"]
    assert got == pytest.approx(_hand(cid, kw, *tables(**kw)), abs=1e-12)


def test_paired_difference_is_paired_and_method_difference_unpaired():
    """Seeds that share a large offset in both modes: the paired F2c sees the small consistent
    difference, an unpaired interval on the same numbers would not; F2b, whose two methods share
    the same offsets by construction here, must not exploit them (its seeds are independent runs)."""
    offsets = 10.0 * Z
    kw = {"returns": {("cbf_filter", "with_cbf"): (5.0, 10.0), ("cbf_filter", "without_cbf"): (4.0, 10.5),
                      ("sac", "with_cbf"): (4.0, 10.0)}}
    table = run(**kw)
    assert table.loc["F2c", "value"] == pytest.approx(-1.0) and table.loc["F2c", "verdict"] == "reproduced"
    low, high, _ = interval("difference", (4.0 + 1.05 * offsets, 5.0 + offsets))
    assert low < 0 < high  # unpaired, the same data straddle 0
    assert table.loc["F2b", "value"] == pytest.approx(1.0) and table.loc["F2b", "verdict"] == "inconclusive"


@pytest.mark.parametrize("method", ["BCa", "percentile"])
def test_the_rules_interval_method_decides_a_skewed_sample(method):
    """A skewed sample placed so that F2a's threshold lies between the BCa and percentile lower
    bounds: the verdict follows the rule's own interval method, computed as scipy computes it."""
    x = np.random.default_rng(3).lognormal(0.0, 1.0, SEEDS)
    lows = {}
    for m in ("BCa", "percentile"):
        res = stats.bootstrap((x,), np.mean, method=m, n_resamples=N_RESAMPLES,
                              random_state=np.random.default_rng(RANDOM_STATE))
        lows[m] = res.confidence_interval.low
    assert abs(lows["BCa"] - lows["percentile"]) > 0.02
    shifted = x + 5.0 - 0.5 * (lows["BCa"] + lows["percentile"])  # intervals move with the sample
    claim = replace(next(c for c in CLAIMS if c.id == "F2a"), interval=method, reproduced_from=MIN_SAMPLES)
    j = judge(claim, (shifted,))
    assert j.interval == method and j.low == pytest.approx(lows[method] + shifted[0] - x[0])
    assert j.verdict == ("reproduced" if lows[method] > min(lows.values()) else "inconclusive")


@pytest.mark.parametrize("n_seeds", [1, MIN_SAMPLES - 1])
def test_fewer_seeds_than_the_minimum_is_inconclusive(n_seeds):
    episodes, values, traj = tables(**scenario("F2a", "true"), **{k: v for k, v in scenario("F6b", "true").items()})
    keep = episodes["seed"] < n_seeds
    table = claims(episodes[keep], values[values["seed"] < n_seeds], traj, T).set_index("id")
    for cid in ("F1a", "F1b", "F2a", "F2b", "F2c", "F3a", "F4a", "F4d", "F5", "F6b", "F7"):
        assert table.loc[cid, "verdict"] == "inconclusive", cid
        assert f"fewer than the {MIN_SAMPLES}" in table.loc[cid, "note"] and table.loc[cid, "interval"] == "none (too few)"
        assert np.isnan(table.loc[cid, "ci_low"])
    assert table.loc["F8", "verdict"] == "reproduced"  # its sample is the 40 starts, not seeds
    one_vs_ten = judge("F2b", (np.array([9.0]), np.linspace(0, 1, 10)))
    assert one_vs_ten.verdict == "inconclusive" and one_vs_ten.n == "1 + 10"


def test_seeds_needed_grows_as_the_effect_shrinks():
    rng = np.random.default_rng(5)
    noise = rng.normal(size=SEEDS)
    noise = (noise - noise.mean()) / noise.std(ddof=1)
    for cid, spread, effects in (("F2a", 1.0, (2.5, 1.2)), ("F4c", 4.0, (4.0, 2.0))):  # betting (simulated), t-se
        claim = next(c for c in CLAIMS if c.id == cid)
        make = (lambda e: (5.0 + e + spread * noise,)) if claim.kind == "mean" else \
            (lambda e: (e + spread * noise, spread * noise[::-1].copy()))
        big, small = (samples_needed(cid, make(e), n_resamples=300) for e in effects)
        assert judge(cid, make(effects[1])).verdict == "inconclusive"
        assert big is not None and small is not None and MIN_SAMPLES <= big < small <= MAX_NEEDED, (cid, big, small)
        assert samples_needed(cid, make(0.0)) is None  # the estimate sits on the threshold
    clear = (1.0 + 0.1 * noise,)  # F1a ("< 2") far below its threshold on [0, 10]: ten seeds cannot say it
    assert 17 <= samples_needed("F1a", clear) <= 60  # 0.8^n > 2.5% below 17: no bound valid on [0, 10] says it
    table = claims(*tables(**mode_returns("F2a", "border")), total_steps=T).set_index("id")
    assert table.loc["F2a", "verdict"] == "inconclusive" and table.loc["F2a", "n_needed"] != ""
    assert (table.loc[table["verdict"] != "inconclusive", "n_needed"] == "").all()


@pytest.mark.parametrize("cid, value, needed", [
    ("F2c", -10.0, None),  # t-se, every seed tied: no spread to plan on (and no verdict, round three)
    ("F2c", 0.0, None),  # tied on the threshold: no effect to plan on
    ("F2a", 3.0, None),  # betting: a sample without spread gives no bound on the effect
    ("F4b", 3.0, None),  # boot-t likewise
])
def test_seeds_needed_with_every_seed_tied(cid, value, needed):
    """The ablation's 5-seed eps = 0.2 run had a rule whose seeds were all equal: the planned seeds
    divided by a zero spread (ZeroDivisionError in the claims rule)."""
    claim = next(c for c in CLAIMS if c.id == cid)
    got = samples_needed(cid, (np.full(5, value),))
    assert got == (max(claim.reproduced_from, MIN_SAMPLES) if needed == "minimum" else needed)


def _power(d: float, n: int) -> float:
    """The true power of the one-sided t test at the rules' level, standardized effect d, n seeds."""
    return float(stats.nct.sf(stats.t.isf(0.025, n - 1), n - 1, d * np.sqrt(n)))


@pytest.mark.parametrize("cid, needs", [("F4c", 33), pytest.param("F4c", 15, marks=pytest.mark.slow),
                                        pytest.param("F6c", 25, marks=pytest.mark.slow)])
def test_seeds_needed_reaches_its_power_on_runs_of_known_truth(cid, needs):
    """Simulated 10-seed runs whose truth needs ``needs`` seeds per method for 80% power: the number
    printed reaches 80% power in at least 75% of them (a plan at the observed effect: about half).
    The t-se rules (noncentral t); the simulated plan of the betting rules below."""
    claim = next(c for c in CLAIMS if c.id == cid)
    # the standardized effect (of a mean, or of a difference of two equal-spread methods) at which
    # ``needs`` seeds give 80% power
    d = next(x for x in np.linspace(0.05, 2, 4000) if _power(x, needs) >= POWER)
    sd = 2.0
    rng = np.random.default_rng([7, needs])
    reached = planned_at_observed = 0
    runs = 200
    for _ in range(runs):
        toward = 1.0 if claim.side == ">" else -1.0
        if claim.kind == "difference":  # two methods: the difference's SD is sqrt(2) x each one's
            a = rng.normal(toward * d * sd * np.sqrt(2), sd, size=SEEDS)
            samples = (a, rng.normal(0.0, sd, size=SEEDS))
        else:
            samples = (rng.normal(claim.threshold + toward * d * sd, sd, size=SEEDS),)
        n = samples_needed(claim, samples, n_resamples=500)  # None: "> MAX_NEEDED", which that many reach
        reached += _power(d, n or MAX_NEEDED) >= POWER
        t_obs = toward * (np.mean(samples[0]) - (np.mean(samples[1]) if len(samples) > 1 else claim.threshold))
        d_obs = t_obs / (np.std(samples[0], ddof=1) * (np.sqrt(2) if len(samples) > 1 else 1))
        m = next((k for k in range(2, 2000) if _power(max(d_obs, 1e-9), k) >= POWER), 2000)
        planned_at_observed += _power(d, m) >= POWER
    assert reached / runs >= EFFECT_CONFIDENCE, f"{cid}: {reached}/{runs} runs' printed n reach 80% power"
    assert planned_at_observed / runs < 0.65  # what the lower bound guards against


def test_p_values_agree_with_the_verdicts_and_holm_steps_down():
    for cid in [c.id for c in CLAIMS]:
        for state in EXPECTED:
            kw = scenario(cid, state)
            table = run(**kw)
            row = table.loc[cid]
            if row["verdict"] == "reproduced":
                assert row["p_value"] < 0.025, (cid, state, row["p_value"])
            elif np.isfinite(row["p_value"]) and row["n"] != "0":
                assert row["p_value"] >= 0.02 or row["note"], (cid, state, row["p_value"])  # bootstrap-t: near
    assert holm({"a": 0.001, "b": 0.012, "c": 0.03}) == {"a": True, "b": True, "c": False}
    assert holm({"a": 0.001, "b": 0.013, "c": 0.02}) == {"a": True, "b": False, "c": False}  # b > 0.025 / 2: stop
    assert holm({"a": 0.009, "b": 0.009, "c": 0.009}) == {"a": False, "b": False, "c": False}  # 0.009 > 0.025 / 3
    table = run(**scenario("F2c", "true"))
    assert set(table["holm"]) <= {"survives", "does not survive", ""}
    assert table.loc["F2c", "holm"] == "survives" and table.loc["F4a", "holm"] == ""
    assert "Holm" in markdown(table.reset_index())
    # the header counts the rules this table judged (not a fixed 17)
    some = claims(*tables(**scenario("F2c", "true")), T, ids=("F2c", "F3b", "F8"))
    assert "Holm (3)" in markdown(some) and "Holm (17)" not in markdown(some)


def test_probability_of_improvement_counts_seed_pairs_on_the_claimed_side():
    a, b = np.array([3.0, 1.0, 2.0, 5.0, 4.0]), np.array([0.0, 2.0, 1.5, 1.0, 0.5])
    value, low, high = probability_of_improvement("F2b", (a, b))
    pairs = [(x > y) + 0.5 * (x == y) for x in a for y in b]
    assert value == pytest.approx(np.mean(pairs)) and low <= value <= high <= 1.0
    assert probability_of_improvement("F4d", (a, b))[0] == pytest.approx(1 - np.mean(pairs))  # F4d claims "<"
    assert np.isnan(probability_of_improvement("F2a", (a,))[0])
    table = run(**scenario("F2b", "true"))
    assert table.loc["F2b", "prob_improvement"] == 1.0 and np.isnan(table.loc["F2a", "prob_improvement"])


def test_f8_is_exact_binomial_and_five_agreeing_starts_are_inconclusive():
    agree, policy = np.ones(5), np.zeros(5)
    assert judge("F8", (agree, policy)).verdict == "inconclusive"  # the case: 5 of 5 agree
    low, high = clopper_pearson(agree)
    assert low == pytest.approx(0.025 ** (1 / 5)) and high == 1.0
    everyone = judge("F8", (np.ones(40), np.repeat(np.arange(4.0), 10)))
    assert everyone.verdict == "reproduced" and everyone.low == pytest.approx(0.025 ** (1 / 40))
    assert "40 starts, 4 policies" == everyone.n
    short = np.ones(F8_MIN_STARTS - 1)
    assert judge("F8", (short, np.zeros(len(short)))).verdict == "inconclusive"
    assert clopper_pearson(short)[0] <= 0.8 < clopper_pearson(np.ones(F8_MIN_STARTS))[0]  # why 17
    k, n = 30, 40
    low, high = clopper_pearson(np.r_[np.ones(k), np.zeros(n - k)])
    assert stats.binom.sf(k - 1, n, low) == pytest.approx(0.025) and stats.binom.cdf(k, n, high) == pytest.approx(0.025)
    assert p_value("F8", (np.r_[np.ones(k), np.zeros(n - k)], np.zeros(n))) == pytest.approx(stats.binom.sf(k - 1, n, 0.8))


def test_batched_intervals_are_the_rules_interval_row_by_row():
    rng = np.random.default_rng(3)
    x, y = rng.gamma(1.0, 1.0, size=(6, 10)), rng.normal(size=(6, 12))
    for method in ("t-se", "boot-t", "log-t", "log-boot-t"):
        low, high = intervals("mean", (x,), method, n_resamples=400)
        one = np.array([interval("mean", (r,), method, n_resamples=400)[:2] for r in x])
        np.testing.assert_allclose(np.c_[low, high], one, rtol=1e-12)
    low, high = intervals("difference", (x, y), "boot-t", n_resamples=400)
    one = np.array([interval("difference", (a, b), "boot-t", n_resamples=400)[:2] for a, b in zip(x, y)])
    np.testing.assert_allclose(np.c_[low, high], one, rtol=1e-12)
    with pytest.raises(ValueError, match="means and differences"):
        intervals("correlation", (x, y), "fisher-t")


def test_f6a_calibration_boundary_holds_its_false_positive_rate_and_the_estimate():
    """The calibration's boundary case for F6a (truth: E[r] at 10 seeds = 0.8; per-seed noise 1.3
    map SDs, as in the issue's example): the chosen interval says "reproduced" rarely, covers the
    truth and holds its estimate; the old percentile interval misses the truth, and BCa (like the
    basic interval, it aims at the noise-free correlation, above E[r]) says "reproduced" of the
    false finding far too often."""
    rng = np.random.default_rng(11)
    base = rng.normal(size=GRID.size ** 2)
    maps = (base + 1.3 * rng.normal(size=(SEEDS, base.size)), base + 1.3 * rng.normal(size=(SEEDS, base.size)))
    claim = next(c for c in CLAIMS if c.id == "F6a")
    (chosen,) = calibrate(claim, maps, reps=60, state_names=("boundary",))
    assert chosen["truth"] == 0.8 and chosen["reproduced"] <= 0.1 and chosen["estimate_inside"] == 1.0
    assert chosen["coverage"] >= 0.85
    (old,) = calibrate(claim, maps, reps=60, method="percentile", state_names=("boundary",))
    assert old["coverage"] <= 0.85 < chosen["coverage"] and old["estimate_inside"] < 0.95
    (bca,) = calibrate(claim, maps, reps=60, method="BCa", state_names=("boundary",))
    assert bca["reproduced"] > 0.2


def test_budget_sweep_table_and_figure(tmp_path):
    short = claims(*tables(**scenario("F4a", "false")), total_steps=T, needed=False)
    long = claims(*tables(**scenario("F4a", "true")), total_steps=T, needed=False)
    table = budget_sweep({"t240k": long, "base": short}, {"base": 1000, "t240k": 4000})
    assert list(table["total_steps"].unique()) == [1000, 4000] and len(table) == 2 * len(CLAIMS)
    at = table.set_index(["total_steps", "id"])["verdict"]
    assert at[(1000, "F4a")] == "not reproduced" and at[(4000, "F4a")] == "reproduced"
    budget_plot.plot(table, tmp_path / "sweep.pdf", scale="test")
    assert (tmp_path / "sweep.pdf").stat().st_size > 5000 and (tmp_path / "sweep.png").exists()


def test_t_se_interval_is_the_t_quantile_times_the_bootstrap_standard_error():
    x = np.array([1.0, 2.0, 4.0, 3.0, 7.0])
    low, high, used = interval("mean", (x,), "t-se")
    res = stats.bootstrap((x,), np.mean, n_resamples=N_RESAMPLES, method="percentile",
                          random_state=np.random.default_rng(RANDOM_STATE))
    half = stats.t.ppf(0.975, 4) * res.standard_error
    assert used == "t-se" and low == pytest.approx(x.mean() - half) and high == pytest.approx(x.mean() + half)
    with pytest.raises(ValueError, match="correlations"):
        interval("mean", (x,), "fisher-z")
    with pytest.raises(ValueError, match="one of"):
        interval("mean", (x,), "studentised")


def test_log_t_interval_stays_positive_and_follows_the_log_scale():
    x = np.array([0.002, 0.017, 0.05, 0.0022, 0.018, 0.018, 0.014, 0.004, 0.0025, 0.009])
    low, high, used = interval("mean", (x,), "log-t")
    res = stats.bootstrap((x,), lambda a, axis=-1: np.log(np.mean(a, axis=axis)), n_resamples=N_RESAMPLES,
                          method="percentile", random_state=np.random.default_rng(RANDOM_STATE))
    half = stats.t.ppf(0.975, len(x) - 1) * res.standard_error
    assert used == "log-t" and 0 < low < x.mean() < high
    assert low == pytest.approx(x.mean() * np.exp(-half)) and high == pytest.approx(x.mean() * np.exp(half))
    assert high / x.mean() > x.mean() / low - 1e-12  # symmetric in log(mean): the long side is the upper one
    with pytest.raises(ValueError, match="non-negative"):
        interval("mean", (x - 0.01,), "log-t")


def test_log_boot_t_matches_a_studentized_bootstrap_written_out():
    """The bootstrap-t of log(mean), recomputed here with numpy's resampling: the two agree to the
    Monte Carlo error, and it is not log-t (on a skewed sample its upper end is further out)."""
    x = np.array([0.0017, 0.0023, 0.0027, 0.0037, 0.0087, 0.0105, 0.012, 0.0179, 0.0184, 0.0507])
    n, m = len(x), x.mean()
    low, high, used = interval("mean", (x,), "log-boot-t", n_resamples=20000)
    se = lambda v: v.std(axis=-1, ddof=1) / np.sqrt(n) / v.mean(axis=-1)
    boot = x[np.random.default_rng(7).integers(n, size=(20000, n))]
    t = (np.log(boot.mean(axis=1)) - np.log(m)) / se(boot)
    q_low, q_high = np.quantile(t, [0.025, 0.975])
    assert used == "log-boot-t" and 0 < low < m < high
    assert low == pytest.approx(m * np.exp(-q_high * se(x)), rel=0.03)
    assert high == pytest.approx(m * np.exp(-q_low * se(x)), rel=0.06)
    log_t = interval("mean", (x,), "log-t")
    assert high > 1.1 * log_t[1]  # the long upper tail of a skewed share's t statistic
    low2, high2, _ = interval("mean", (1000 * x,), "log-boot-t", n_resamples=20000)
    assert (low2, high2) == pytest.approx((1000 * low, 1000 * high))  # scale-equivariant, as a share's unit is
    with pytest.raises(ValueError, match="non-negative"):
        interval("mean", (x - 0.01,), "log-boot-t")


@pytest.mark.parametrize("state, want", [("true", "inconclusive"), ("false", "not reproduced"),
                                         ("border", "inconclusive")])
def test_f5_can_be_refuted_and_never_confirmed(state, want):
    """Round three: on the declared shares (lognormal of CV 2: 7.9% false "reproduced" at 40 seeds)
    no interval held F5's claimed end within 40 seeds, so F5 never says "reproduced"; its other end
    holds from 5."""
    rng = np.random.default_rng(11)
    mean = {"true": 0.002, "false": 0.05, "border": 0.01}[state]
    shares = mean * rng.gamma(1.0, 1.0, size=30)
    shares *= mean / shares.mean()
    j = judge("F5", (shares,))
    assert j.verdict == want and j.interval == "log-boot-t" and j.n == "30"
    if state == "true":
        assert j.high < 0.01 and "says reproduced only from never" in j.note
        assert samples_needed("F5", (shares,)) is None  # no number of seeds makes it say so
    fewer = judge("F5", (shares[:5],))  # "not reproduced" from 5, never "reproduced"
    assert fewer.verdict in (("not reproduced", "inconclusive") if state == "false" else ("inconclusive",))


def test_calibration_reports_the_rate_as_judged_below_a_rules_minimum():
    f4d = next(c for c in CLAIMS if c.id == "F4d")  # "reproduced" from 10 seeds
    grid = np.arange(1, 11) / 10
    fractions = (grid[[0, 1, 1, 2, 3, 3, 4, 6, 8, 9]], grid[[1, 1, 2, 2, 3, 4, 5, 5, 7, 9]])
    (below,) = calibrate(f4d, fractions, reps=400, n=5, state_names=("boundary",))
    (at,) = calibrate(f4d, fractions, reps=400, n=f4d.reproduced_from, state_names=("boundary",))
    assert below["reproduced"] > 0 and below["judged_reproduced"] == 0.0  # the interval alone errs; judge does not
    assert at["judged_reproduced"] == at["reproduced"] and at["reproduced_from"] == f4d.reproduced_from


def test_per_seed_table_and_its_figure(tmp_path):
    """The claims rule's per-seed table holds every computed rule's seeds, the stored samples come
    back as they went, and the per-seed figure draws one panel per rule."""
    from guardrl.analysis.claims import SAMPLE_LABELS, load_samples, per_seed_table, rule_samples, save_samples
    from guardrl.plots import claims_seeds

    kw = scenario("F6a", "true")
    samples = rule_samples(*tables(**kw), total_steps=T)
    seeds = per_seed_table(samples)
    computed = [c.id for c in CLAIMS if not isinstance(samples[c.id], str)]
    assert list(dict.fromkeys(seeds["id"])) == computed and set(SAMPLE_LABELS) == {c.id for c in CLAIMS}
    assert (seeds[seeds["id"] == "F2b"].groupby("sample").size() == SEEDS).all()
    assert len(seeds[seeds["id"] == "F8"]) == 40 and set(seeds.loc[seeds["id"] == "F8", "value"]) <= {0.0, 1.0}
    f6a = seeds[seeds["id"] == "F6a"]["value"]
    assert len(f6a) == SEEDS and (f6a > 0.5).all()  # each Decay seed's map near Filter's mean map
    path = tmp_path / "samples.npz"
    save_samples(samples, path)
    first = path.read_bytes()
    import time

    time.sleep(2.1)  # a zip member's stamp has a 2 s resolution: cross at least one tick
    save_samples(samples, path)
    assert path.read_bytes() == first  # the bytes are a function of the numbers (CI compares runs)
    back = load_samples(path)
    assert set(back) == set(computed)
    for cid in computed:
        for a, b in zip(samples[cid], back[cid]):
            np.testing.assert_allclose(a, b, atol=1e-6)
    verdicts = claims(*tables(**kw), total_steps=T, needed=False)
    out = tmp_path / "claims_seeds.pdf"
    claims_seeds.plot(seeds, verdicts, out, scale="test")
    assert out.stat().st_size > 0 and out.with_suffix(".png").stat().st_size > 0


def test_f6a_says_what_its_verdict_is_about_and_estimates_the_noise_free_correlation():
    """Two methods' maps whose noise-free correlation is 0.8, seen through seed noise as large as the
    signal: the seed-averaged r falls short of 0.8 (what the rule judges, E[r_n]); Spearman's
    correction recovers about 0.8; the note says which is which."""
    from guardrl.analysis.claims import noise_free_correlation

    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(2, 400))
    mixed = 0.8 * a + 0.6 * b
    rs, rhos = [], []
    for _ in range(20):
        decay = mixed + 1.0 * rng.normal(size=(SEEDS, 400)) * np.sqrt(SEEDS / 2)
        filt = a + 1.0 * rng.normal(size=(SEEDS, 400)) * np.sqrt(SEEDS / 2)
        rs.append(np.corrcoef(decay.mean(0), filt.mean(0))[0, 1])
        rhos.append(noise_free_correlation(decay, filt))
    assert np.mean(rs) < 0.6 and abs(np.mean(rhos) - 0.8) < 0.05
    table = run(**scenario("F6a", "true"))
    assert "E[r_n]" in table.loc["F6a", "note"] and "rho estimated" in table.loc["F6a", "note"]


@pytest.mark.slow
def test_the_simulated_seeds_needed_of_a_betting_rule_reach_their_power():
    """F2a's plan (simulated with its betting bound, at the 75% lower bound of the effect): on 10-seed
    runs of a known population, the printed n reaches 80% power in at least 75% of them."""
    rng = np.random.default_rng(3)
    truth = lambda k: np.clip(rng.normal(6.5, 2.0, size=k), 0.0, 10.0)  # noqa: E731

    def power(n, runs=400):
        low = np.array([judge("F2a", (truth(n),)).low for _ in range(runs)])
        return float(np.mean(low > 5.0))

    planned = [samples_needed("F2a", (truth(10),)) for _ in range(24)]
    # None: "> 100" (or no effect the bound can plan on), which that many reach
    reached = [power(n or 100, runs=150) >= 0.8 for n in planned]
    assert np.mean(reached) >= EFFECT_CONFIDENCE, planned
