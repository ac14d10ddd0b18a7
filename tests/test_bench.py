"""The benchmarks' arithmetic: what they compute from measurements, not the measurements."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from guardrl.analysis.claims import CLAIMS

ROOT = Path(__file__).resolve().parents[1]


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_update_flops_scale_with_the_network():
    bench = _load("training_throughput")
    small, big = bench.update_flops([64, 64]), bench.update_flops([256, 256])
    assert 30e6 < small < 50e6 and 500e6 < big < 700e6  # the issue's ~40 and ~600 MFLOP
    assert bench.update_flops([64, 64], batch=512) == pytest.approx(2 * small)


def _episodes(rates: dict[tuple[str, str], list[float]]) -> pd.DataFrame:
    rows = []
    for (method, backend), per_seed in rates.items():
        for seed, rate in enumerate(per_seed):
            for ep in range(20):
                rows.append({"backend": backend, "method": method, "seed": seed, "mode": "with_cbf",
                             "goal_reached": ep < round(20 * rate)})
    return pd.DataFrame(rows)


def test_agreement_flags_a_backend_that_learns_differently():
    bench = _load("backend_agreement")
    same = [0.5, 0.6, 0.4, 0.55, 0.45, 0.5, 0.65, 0.35, 0.5, 0.6]
    table = bench.agreement(_episodes({("sac", "sb3"): same, ("sac", "vectorized"): same[::-1][:-1] + [0.55],
                                       ("cbf_filter", "sb3"): same, ("cbf_filter", "vectorized"): [0.95] * 9 + [0.9]}))
    ok = {(m, b): v for m, b, v in zip(table["method"], table["backend"], table["other_mean_inside"])}
    assert ok[("sac", "sb3")] and ok[("sac", "vectorized")]
    assert not ok[("cbf_filter", "sb3")] and not ok[("cbf_filter", "vectorized")]
    assert (table["ci_low"] <= table["goal_rate"]).all() and (table["goal_rate"] <= table["ci_high"]).all()


def _eval_runs(shift: float, total: int = 100) -> pd.DataFrame:
    """An ``eval_runs.csv`` of two methods, 10 seeds, evaluations at 20..100; the final window (80, 100]
    holds step 100 only, where seed s of each method scores 0.05 s + ``shift`` (one method shifted)."""
    rows = []
    for method, extra in (("sac", 0.0), ("cbf_filter", shift)):
        for seed in range(10):
            for step in range(20, total + 1, 20):
                rate = 0.05 * seed + (extra if step == total else -1.0)
                rows.append({"method": method, "seed": seed, "step": step, "mode": "with_cbf",
                             "goal_reached": rate, "return": 10 * rate})
    return pd.DataFrame(rows)


def test_run_agreement_compares_final_windows_and_flags_a_shift():
    bench = _load("backend_agreement")
    table = bench.run_agreement({"vectorized": _eval_runs(0.0), "jax": _eval_runs(0.4)}).set_index(["method", "metric"])
    assert table.loc[("sac", "goal_rate"), "vectorized"] == pytest.approx(0.225)  # mean of 0.05 s, step 100 only
    assert table.loc[("sac", "return"), "jax - vectorized"] == pytest.approx(0.0)
    assert table.loc[("sac", "return"), "holds 0"] and table.loc[("sac", "return"), "each inside the other's"]
    assert table.loc[("cbf_filter", "goal_rate"), "jax - vectorized"] == pytest.approx(0.4)
    assert not table.loc[("cbf_filter", "goal_rate"), "holds 0"]
    assert not table.loc[("cbf_filter", "return"), "each inside the other's"]


def test_claims_calibration_summary_holds_each_rule_to_both_errors():
    bench = _load("claims_calibration")
    rows = []
    for c in CLAIMS:
        for n, yes, no in ((c.reproduced_from, 0.03, 0.02), (2 * c.reproduced_from, 0.04, 0.07 if c.id == "F2c" else 0.01)):
            rows.append({"id": c.id, "n": n, "population": "normal", "judged_reproduced_ucb": yes,
                         "judged_not_reproduced_ucb": no, "misses": max(yes, no) > 0.05})
    wide = bench.summary(pd.DataFrame(rows)).set_index("id")
    f2c = wide.loc["F2c"]
    assert not f2c["met"] and f2c["false_not_reproduced_ucb"] == 0.07 and f2c["at_not"].startswith("n=")
    assert wide.loc["F1b", "met"] and wide.loc["F1b", "false_reproduced_ucb"] == 0.04
    # the family: Bonferroni's sum of the rules' worst false-"reproduced" bounds, nothing smaller
    assert bench.family(pd.DataFrame(rows)) == pytest.approx(0.04 * len(CLAIMS))
    assert bench.family(pd.DataFrame(rows), ("F1b", "F2c")) == pytest.approx(0.08)


def test_claims_calibration_reads_the_smallest_n_that_stays_under_five_percent_for_each_error():
    bench = _load("claims_calibration")
    assert bench._from(pd.Series({10: 0.051, 15: 0.055, 20: 0.0445, 25: 0.041})) == 20
    assert bench._from(pd.Series({10: 0.04, 15: 0.06, 20: 0.03})) == 20  # a rise later resets it
    assert bench._from(pd.Series({10: 0.06, 20: 0.07})) == "none"
    rows = [("t-se", (0.11, 0.08, 0.06, 0.04), (0.01, 0.01, 0.01, 0.01)),
            ("boot-t", (0.06, 0.02, 0.02, 0.02), (0.09, 0.03, 0.02, 0.02)),
            ("log-t", (0.2, 0.2, 0.2, 0.2), (0.2, 0.2, 0.2, 0.2))]  # holds neither end
    choice = pd.DataFrame([{"id": cid, "method": m, "n": n, "worst_reproduced_ucb": u, "worst_not_reproduced_ucb": v}
                           for cid in ("F4c", "F6b") for m, yes, no in (rows if cid == "F4c" else rows[2:])
                           for n, u, v in zip((5, 10, 20, 40), yes, no)])
    rec = bench.recommend(choice).set_index("id")
    # each end its own method: boot-t says "reproduced" from 10, t-se "not reproduced" from 5
    assert tuple(rec.loc["F4c"]) == ("boot-t", 10, "t-se", 5)
    # an end no method holds within the seeds tried never decides
    from guardrl.analysis.claims import NEVER
    assert rec.loc["F6b", "reproduced_from"] == NEVER and rec.loc["F6b", "not_reproduced_from"] == NEVER
    # the betting bound's open end (F4b's lower: a w/o CBF return is unbounded below) is never chosen
    by = {c.id: c for c in CLAIMS}
    assert bench._open_end(by["F4b"], "betting", "reproduced") and not bench._open_end(by["F4b"], "betting",
                                                                                        "not reproduced")


def test_claims_calibration_reads_only_the_claims_rules_samples(tmp_path):
    """The shapes of a run are the claims rule's own samples (its inputs: the configured seeds):
    an evaluation file of a seed the config does not list is not read."""
    bench = _load("claims_calibration")
    from guardrl.analysis.claims import load_samples, save_samples

    run = tmp_path / "results" / "laptop" / "base"
    (run / "eval" / "sac").mkdir(parents=True)
    for seed in range(4):  # seeds 2 and 3: left over from another config
        (run / "eval" / "sac" / f"seed{seed}.csv").write_text("not read\n")
    with pytest.raises(SystemExit, match="claims_samples.npz"):
        bench.run_samples(run)
    samples = {c.id: (np.arange(2.0),) * (2 if c.kind in ("difference", "correlation", "proportion") else 1)
               for c in CLAIMS}
    samples["F6a"] = (np.ones((2, 3)), np.ones((2, 3)))
    (run / "tables").mkdir()
    save_samples({c: "not computed" for c in samples}, run / "tables" / "claims_samples.npz")
    with pytest.raises(SystemExit, match="holds no rule's samples"):
        bench.run_samples(run)
    save_samples({**samples, "F7": "no cbf_decay runs"}, run / "tables" / "claims_samples.npz")
    assert "F7" not in bench.run_samples(run)  # a partial run holds the rules it has
    save_samples(samples, run / "tables" / "claims_samples.npz")
    got = bench.run_samples(run)
    assert all(len(got[c.id][0]) == 2 for c in CLAIMS) and got["F6a"][0].shape == (2, 3)
    assert load_samples(run / "tables" / "claims_samples.npz").keys() == got.keys()


def test_claims_calibration_holds_each_rule_on_the_declared_populations_and_every_reference_run(monkeypatch, tmp_path):
    """A rule's populations are the declared ones and each reference run's own; both errors are
    measured on each; the targets are the rule's minimums and twice them; stored shapes load back."""
    bench = _load("claims_calibration")
    from dataclasses import replace

    claim = replace(next(c for c in CLAIMS if c.id == "F4b"), reproduced_from=10)
    monkeypatch.setattr(bench, "CLAIMS", [claim])
    rng = np.random.default_rng(0)
    sets = {"even": {"F4b": (rng.normal(size=10),)}, "tied": {"F4b": (np.r_[np.full(8, 10.0), -20.0, -40.0],)}}
    pops = bench.population_set(claim, sets)
    names = [p.name for p in pops]
    assert "10% failing (mixture)" in names and names[-2:] == ["reference even", "reference tied"]
    # a 10% failing mixture fools a 10-seed interval (a third of the draws miss every failing seed)
    mixture = next(p for p in pops if p.name == "10% failing (mixture)")
    cell = bench.errors(claim, mixture, 10, "boot-t", reps=400)
    assert cell["reproduced"] > 0.1 and cell["reproduced_ucb"] > cell["reproduced"]
    decide = bench.decide_table(sets, reps=200, map_reps=10)
    assert set(decide["n"]) == {5, 10, 20} and set(decide["population"]) == set(names)
    below = decide[decide["n"] == 5]  # under reproduced_from: a false "reproduced" is not said there
    assert (below["judged_reproduced_ucb"] == 0).all() and (below["judged_not_reproduced_ucb"] > 0).all()
    wide = bench.summary(decide).iloc[0]
    assert not wide["met"] and "10% failing" in wide["at"]

    with pytest.raises(SystemExit, match="no stored shapes"):
        bench.load_shapes(tmp_path)
    bench.save_shapes(sets["tied"], "tied", tmp_path)
    bench.save_shapes(sets["even"], "even", tmp_path)
    got = bench.load_shapes(tmp_path)
    assert list(got) == ["even", "tied"] and np.array_equal(got["tied"]["F4b"][0], sets["tied"]["F4b"][0])


def test_the_stored_reference_runs_hold_their_rules():
    """The calibration's reference runs are stored: three whole runs, and the 1e6 run's CBF Filter
    (its only per-seed values that were published: nine seeds at 10, one at 8.67)."""
    bench = _load("claims_calibration")
    sets = bench.load_shapes()
    whole = {name for name, samples in sets.items() if all(c.id in samples for c in CLAIMS)}
    assert len(whole) >= 3 and all(min(len(a) for a in sets[n]["F4a"]) >= 10 for n in whole)
    assert set(sets["budget_t1m_f2a"]) == {"F2a"} and sets["budget_t1m_f2a"]["F2a"][0].mean() == pytest.approx(9.867, abs=1e-3)


def test_the_rules_follow_the_published_choice():
    """claims.CLAIMS is what the published calibration chose (docs/figures/calibration/
    calibration_recommended.md): each rule's interval and the seeds from which it says each verdict."""
    rows = [[cell.strip() for cell in line.strip("|").split("|")]
            for line in (ROOT / "docs/figures/calibration/calibration_recommended.md").read_text().splitlines()
            if line.startswith("| F")]
    chosen = {cid: (interval, int(yes), refute, int(no)) for cid, interval, yes, refute, no in rows}
    rules = {c.id: (c.ends()[0], c.reproduced_from, c.ends()[1], c.not_reproduced_from) for c in CLAIMS}
    assert chosen == rules


def test_the_thread_probe_reads_this_process_threads_and_switches():
    """bench/jax_threads.py's /proc readings: every thread's CPU ticks, and context switches that grow."""
    import os
    import threading
    import time

    jt = _load("jax_threads")
    stop = threading.Event()
    worker = threading.Thread(target=lambda: [sum(range(1000)) for _ in iter(lambda: stop.is_set(), True)])
    worker.start()
    try:
        before, sw0 = jt._ticks(os.getpid()), jt._switches(os.getpid())
        time.sleep(0.3)
        after, sw1 = jt._ticks(os.getpid()), jt._switches(os.getpid())
    finally:
        stop.set()
        worker.join()
    assert len(after) >= 2 and os.getpid() in after  # the main thread's id is the pid
    assert sum(after.values()) > sum(before.values())  # the busy worker's ticks
    assert sw1 >= sw0 > 0


def test_the_vmap_layout_is_a_pseudo_backend_of_jax():
    """Issue 29's statistical check trains ``jax`` (seed_axis map) against ``jax-vmap``."""
    bench = _load("backend_agreement")
    vmap, mapped = bench.config("jax-vmap", 1000), bench.config("jax", 1000)
    assert (vmap.train.backend, vmap.train.seed_axis) == ("jax", "vmap")
    assert (mapped.train.backend, mapped.train.seed_axis) == ("jax", "map")
    assert vmap.sac == mapped.sac and "jax-vmap" in bench.STACKED


def test_rule_resources_reads_every_benchmark_file_through_the_layout(tmp_path, capsys):
    """Benchmarks of a variant's and of the scale's rules, found by Layout.bench_files, one row per rule."""
    import importlib.util

    from guardrl.layout import Layout

    layout = Layout("demo")
    root = tmp_path / layout.results
    for path in (layout.bench("base", "evaluate/sac/seed0"), layout.bench("base", "evaluate/sac/seed1"),
                 layout.bench(None, "claims_by_variant")):
        (tmp_path / path).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / path).write_text("s\tmax_rss\n1.5\t100\n")
    assert [r for r, _ in layout.bench_files(root)] == ["claims_by_variant", "evaluate", "evaluate"]
    spec = importlib.util.spec_from_file_location("rule_resources", ROOT / "bench" / "rule_resources.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    mod.main(str(root))
    out = capsys.readouterr().out
    assert "| evaluate" in out and "| claims_by_variant" in out


def test_the_step_profile_loops_every_piece_and_counts_an_updates_flops_as_the_throughput_bench_does():
    import jax.numpy as jnp

    profile, throughput = _load("step_profile"), _load("training_throughput")
    looped = profile._looped(lambda state, data: state * data, steps=7)
    got = float(looped(jnp.ones(3), jnp.array([1.0, 2.0, 3.0])))
    assert got == pytest.approx(7 * (1 + 2 + 3))  # all 7 iterations ran and fed the accumulator
    cfg, carry = profile.warm_carry([16, 16], seeds=2, steps=150)
    stats = profile.hlo_stats(profile.jax.jit(lambda c: profile.J.make_chunk(cfg, profile.spec(profile.METHOD), 2)(c)),
                              carry, cfg)
    assert stats["one update: FLOPs"] == pytest.approx(throughput.update_flops([16, 16]), rel=0.1)
    assert stats["one update: dots"] > 0 and stats["chunk: while loops"] > 0
    names = set(profile.pieces(cfg, carry))
    assert {"critics: forward and backward", "the whole update (sac_update)"} <= names


def test_the_levers_stacked_critics_are_the_backends_two_critics_and_its_bits_check_tells_them_apart():
    import jax
    import jax.numpy as jnp

    levers = _load("step_levers")
    keys = iter(jax.random.split(jax.random.PRNGKey(0), 16))
    sizes = [(16, 5), (16, 16), (1, 16)]  # obs 4 + action 1 -> 16 -> 16 -> 1
    critic = {f"qf{q}.{2 * i}.{part}": jax.random.normal(next(keys), shape if part == "weight" else shape[:1])
              for q in range(2) for i, shape in enumerate(sizes) for part in ("weight", "bias")}
    obs, action = jax.random.normal(next(keys), (8, 4)), jax.random.normal(next(keys), (8, 1))
    stacked, two = levers.q_values_stacked(critic, obs, action), levers.J.q_values(critic, obs, action)
    assert stacked.shape == two.shape == (2, 8, 1)
    assert jnp.allclose(stacked, two, atol=1e-4) and not jnp.allclose(two[0], two[1])  # each critic its own
    assert levers.same_bits((two,), (two,)) and not levers.same_bits((two,), (two + 1e-3,))
    flops = levers.update_flops(*levers.warm_carry([16, 16], 2, 2))
    assert flops == pytest.approx(_load("training_throughput").update_flops([16, 16]), rel=0.1)
