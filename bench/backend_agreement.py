"""Statistical check that the backends learn alike on the real task.

    python bench/backend_agreement.py [--steps 50000] [--seeds 10] [--jobs 2] [--backends sb3 vectorized]
                                      [--methods sac cbf_filter] [--out results/backend_agreement]

Trains --methods (default ``sac`` and ``cbf_filter``) on --seeds seeds with each of --backends
(default sb3 and vectorized; e.g. ``--backends vectorized jax --methods sac cbf_filter cbf_reward
cbf_decay`` for issue 17's check; ``--backends jax jax-vmap --methods cbf_decay cbf_filter --steps 60000``
for issue 29's check of the ``vmap`` seed layout against ``map``) at the same budget (the
laptop scale's settings: [64, 64] networks, SB3's other defaults, the paper's env and CBF),
evaluates each final policy on the 15 pinned scenarios w/ CBF, and compares per method the
seed-mean goal rate of the two backends: each mean should lie in the other's bootstrap 95%
interval (``scipy.stats.bootstrap``, BCa, seeded). Runs go to --out (resumed or reused on a
rerun); the table is printed and written beside them as ``agreement.csv`` and ``.md``.

    python bench/backend_agreement.py --runs vectorized=../laptop-run/results/laptop/base jax=results/laptop/base
                                      [--out results/backend_agreement/laptop]

compares two pipeline runs of one scale made with different backends instead (issue 17's
statistical check: the laptop scale, 10 seeds, all four methods), from their evaluation tables
(``tables/eval_runs.csv``): per method, mode (w/ and w/o CBF) and metric (goal rate, return), each
run's final-window seed mean (SPEC section 6's statistic) with the claims' interval (``t-se``), and
whether each mean lies inside the other's interval; beside it, the unpaired interval of the
difference of the two means (``jax`` minus ``vectorized``) and whether it holds 0 (a two-sample test
at 5% per row). Under equal backends a mean lies inside the other's 95% interval only about 80%
of the time at 10 seeds (the two means differ by sqrt(2) standard errors), so some of the 32
"inside" checks fail by chance; the difference's interval is the test with a stated error rate.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from guardrl.analysis.aggregate import bootstrap_ci
from guardrl.config_loader import from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("sac", "cbf_filter")
#: Backends that train all of a method's seeds in one job (sb3 trains one seed per job).
STACKED = ("vectorized", "jax", "jax-vmap")


#: Pseudo-backends: a backend with another layout of its seeds (``jax-vmap``: the jax backend with
#: ``train.seed_axis: vmap``, issue 29's statistical check against the mapped layout, ``jax``).
LAYOUTS = {"jax-vmap": ("jax", {"seed_axis": "vmap"})}


def config(backend: str, steps: int):
    laptop = load_config(ROOT / "workflow/config/laptop.yaml").to_dict()
    name, extra = LAYOUTS.get(backend, (backend, {}))
    return from_dict({"sac": laptop["sac"], "train": {"backend": name, "total_steps": steps, "eval_every": steps,
                                                        "checkpoint_every": steps, **extra},
                      "values": {"fractions": [1.0]}})


def job(backend: str, method: str, seeds: list[int], steps: int, out: str) -> pd.DataFrame:
    """Train (or reuse) the runs of one job and evaluate their final snapshots w/ CBF."""
    import torch

    from guardrl.evaluate import evaluate_run
    from guardrl.train import train_seeds

    torch.set_num_threads(1)
    cfg = config(backend, steps)
    dirs = train_seeds(cfg, method, seeds, [Path(out) / backend / method / f"seed{s}" for s in seeds], progress=False)
    tables = [evaluate_run(d, cfg, progress=False) for d in dirs]
    table = pd.concat(tables, ignore_index=True)
    table.insert(0, "backend", backend)
    return table


def agreement(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per method and backend: the seed-mean w/ CBF goal rate, its BCa 95% interval, and whether
    the other backend's mean lies inside it."""
    with_cbf = episodes[episodes["mode"] == "with_cbf"].astype({"goal_reached": float})
    per_seed = with_cbf.groupby(["method", "backend", "seed"], as_index=False)["goal_reached"].mean()
    rows = []
    for (method, backend), part in per_seed.groupby(["method", "backend"]):
        low, high = bootstrap_ci(part["goal_reached"].to_numpy(), method="BCa")
        rows.append({"method": method, "backend": backend, "goal_rate": part["goal_reached"].mean(),
                     "ci_low": low, "ci_high": high, "n_seeds": len(part)})
    table = pd.DataFrame(rows)
    other = {(m, b): g for m, b, g in zip(table["method"], table["backend"], table["goal_rate"])}
    backends = sorted(set(table["backend"]))
    table["other_mean_inside"] = [
        all(lo <= other[(m, o)] <= hi for o in backends if o != b and (m, o) in other)
        for m, b, lo, hi in zip(table["method"], table["backend"], table["ci_low"], table["ci_high"])
    ]
    return table


#: The metrics compared between two runs: the final-window goal rate and return.
RUN_METRICS = ("goal_reached", "return")


def run_agreement(tables: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """Two runs' evaluation tables (label -> ``eval_runs.csv``) compared per method, mode and metric
    on SPEC section 6's final-window seed means (the claims' ``t-se`` interval)."""
    from guardrl.analysis.claims import in_final_window, interval

    (a, ta), (b, tb) = tables.items()
    windows = {}
    for label, table in tables.items():
        total = int(table["step"].max())
        windows[label] = (table[in_final_window(table["step"], total)]
                          .groupby(["method", "mode", "seed"])[list(RUN_METRICS)].mean())
    rows = []
    pairs = sorted(set(windows[a].index.droplevel("seed")) & set(windows[b].index.droplevel("seed")))
    if not pairs:
        raise ValueError(f"the runs {a!r} and {b!r} share no method")
    for method, mode in pairs:
        for metric in RUN_METRICS:
            x, y = (windows[k].loc[(method, mode)][metric].to_numpy() for k in (a, b))
            (lx, hx, _), (ly, hy, _) = (interval("mean", (v,), "t-se") for v in (x, y))
            ld, hd, _ = interval("difference", (y, x), "t-se")
            inside = bool(lx <= y.mean() <= hx and ly <= x.mean() <= hy)
            rows.append({"method": method, "mode": mode, "metric": metric.replace("goal_reached", "goal_rate"),
                         a: x.mean(), f"{a} interval": f"[{lx:.3g}, {hx:.3g}]", b: y.mean(),
                         f"{b} interval": f"[{ly:.3g}, {hy:.3g}]", "each inside the other's": inside,
                         f"{b} - {a}": y.mean() - x.mean(),
                         "difference interval": f"[{ld:.3g}, {hd:.3g}]", "holds 0": bool(ld <= 0 <= hd),
                         "seeds": f"{len(x)} + {len(y)}"})
    return pd.DataFrame(rows)


def compare_runs(specs: list[str], out: Path) -> None:
    """``--runs label=results/<scale>/<variant> label=...``: the table, printed and written to ``out``."""
    tables = {}
    for spec in specs:
        label, _, folder = spec.partition("=")
        path = Path(folder) / "tables" / "eval_runs.csv"
        if not label or not path.is_file():
            raise SystemExit(f"--runs wants label=RUN_FOLDER with RUN_FOLDER/tables/eval_runs.csv; got {spec!r}")
        tables[label] = pd.read_csv(path)
    table = run_agreement(tables)
    inside, zero = int(table["each inside the other's"].sum()), int(table["holds 0"].sum())
    out.mkdir(parents=True, exist_ok=True)
    table.to_csv(out / "agreement.csv", index=False)
    text = (f"{' vs '.join(tables)}: final-window seed means (SPEC section 6), t-se 95% intervals; "
            f"{inside}/{len(table)} rows with each mean inside the other's "
            f"interval, {zero}/{len(table)} with the difference's interval holding 0\n\n")
    text += table.to_markdown(index=False, floatfmt=".3f") + "\n"
    (out / "agreement.md").write_text(text)
    print(text)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2, help="processes at once (one core each)")
    parser.add_argument("--backends", nargs=2, default=["sb3", "vectorized"], choices=["sb3", *STACKED])
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--out", default=str(ROOT / "results" / "backend_agreement"))
    parser.add_argument("--runs", nargs=2, metavar="LABEL=RUN_FOLDER",
                        help="compare two pipeline runs' evaluations instead of training (e.g. "
                             "vectorized=../laptop-run/results/laptop/base jax=results/laptop/base)")
    args = parser.parse_args()
    if args.runs:
        return compare_runs(args.runs, Path(args.out))
    seeds = list(range(args.seeds))
    tasks = [(b, m, seeds) for b in args.backends if b in STACKED for m in args.methods]
    tasks += [("sb3", m, [s]) for m in args.methods for s in seeds if "sb3" in args.backends]
    with ProcessPoolExecutor(args.jobs) as pool:
        parts = list(pool.map(job, *zip(*tasks), [args.steps] * len(tasks), [args.out] * len(tasks)))
    table = agreement(pd.concat(parts, ignore_index=True))
    out = Path(args.out)
    table.to_csv(out / "agreement.csv", index=False)
    text = (f"{' vs '.join(args.backends)}: {args.steps} steps, {args.seeds} seeds, w/ CBF goal rate of the final "
            "policy (15 episodes)\n\n")
    text += table.to_markdown(index=False, floatfmt=".3f") + "\n"
    (out / "agreement.md").write_text(text)
    print(text)


if __name__ == "__main__":
    main()
