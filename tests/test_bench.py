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


def test_claims_calibration_summary_reads_the_boundary_and_margins():
    bench = _load("claims_calibration")
    rows = []
    for c in CLAIMS:
        judged = 10 >= c.reproduced_from  # F5 says "reproduced" from 20 seeds: at 10 never
        rows += [{"id": c.id, "state": "boundary", "truth": c.threshold, "n": 10, "method": c.interval,
                  "reproduced": 0.04, "judged_reproduced": 0.04 if judged else 0.0, "not_reproduced": 0.01,
                  "inconclusive": 0.95, "coverage": 0.95, "estimate_inside": 1.0},
                 {"id": c.id, "state": "true", "truth": c.threshold + 1, "n": 10, "method": c.interval,
                  "reproduced": 0.7, "judged_reproduced": 0.7 if judged else 0.0, "not_reproduced": 0.0,
                  "inconclusive": 0.3, "coverage": 0.91, "estimate_inside": 1.0},
                 {"id": c.id, "state": "false", "truth": np.nan, "n": 10, "method": c.interval}]
    long = pd.DataFrame(rows)
    wide = bench.summary(long).set_index("id")
    judged = wide["reproduced_from"] <= 10
    assert (wide.loc[judged, "fpr_boundary"] == 0.04).all() and (wide.loc[judged, "power_true"] == 0.7).all()
    assert (wide.loc[~judged, "fpr_boundary"] == 0.0).all() and (wide.loc[~judged, "power_true"] == 0.0).all()
    assert (wide["fpr_interval"] == 0.04).all() and wide.loc["F5", "reproduced_from"] == 20
    assert wide["coverage_false"].isna().all() and (wide["coverage_true"] == 0.91).all()
    cmp = bench.compare(long).set_index("id")
    assert cmp.loc["F1a"].iloc[0] == "0.040 / 0.910"


def test_claims_calibration_reads_the_smallest_n_that_stays_under_five_percent():
    bench = _load("claims_calibration")
    assert bench._from(pd.Series({10: 0.051, 15: 0.055, 20: 0.0445, 25: 0.041})) == 20
    assert bench._from(pd.Series({10: 0.04, 15: 0.06, 20: 0.03})) == 20  # a rise later resets it
    assert bench._from(pd.Series({10: 0.06, 20: 0.07})) == "none"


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
