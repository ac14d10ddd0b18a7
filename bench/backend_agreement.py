"""Statistical check that the backends learn alike on the real task.

    python bench/backend_agreement.py [--steps 50000] [--seeds 10] [--jobs 2] [--backends sb3 vectorized]
                                      [--methods sac cbf_filter] [--out results/backend_agreement]

Trains --methods (default ``sac`` and ``cbf_filter``) on --seeds seeds with each of --backends
(default sb3 and vectorized; e.g. ``--backends vectorized jax --methods sac cbf_filter cbf_reward
cbf_decay`` for issue 17's check) at the same budget (the
laptop scale's settings: [64, 64] networks, SB3's other defaults, the paper's env and CBF),
evaluates each final policy on the 15 pinned scenarios w/ CBF, and compares per method the
seed-mean goal rate of the two backends: each mean should lie in the other's bootstrap 95%
interval (``scipy.stats.bootstrap``, BCa, seeded). Runs go to --out (resumed or reused on a
rerun); the table is printed and written beside them as ``agreement.csv`` and ``.md``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import pandas as pd

from guardrl.analysis.aggregate import bootstrap_ci
from guardrl.config import from_dict, load_config

ROOT = Path(__file__).resolve().parents[1]
METHODS = ("sac", "cbf_filter")
#: Backends that train all of a method's seeds in one job (sb3 trains one seed per job).
STACKED = ("vectorized", "jax")


def config(backend: str, steps: int):
    laptop = load_config(ROOT / "workflow/config/laptop.yaml").to_dict()
    return from_dict({"sac": laptop["sac"], "train": {"backend": backend, "total_steps": steps, "eval_every": steps,
                                                        "checkpoint_every": steps}, "values": {"fractions": [1.0]}})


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2, help="processes at once (one core each)")
    parser.add_argument("--backends", nargs=2, default=["sb3", "vectorized"], choices=["sb3", *STACKED])
    parser.add_argument("--methods", nargs="+", default=list(METHODS))
    parser.add_argument("--out", default=str(ROOT / "results" / "backend_agreement"))
    args = parser.parse_args()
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
