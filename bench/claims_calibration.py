"""Calibration of the verdict machinery on synthetic runs of known truth (SPEC section 6).

    python bench/claims_calibration.py [--run results/laptop/base] [--reps 500] [--out results/calibration]

For every one of the 17 rules, synthetic per-seed data with a real run's per-seed spreads
(by default the published laptop run's, stored in ``bench/claims_calibration_shapes.npz``;
``--run`` reads another run's tables and ``--save-shapes`` stores them), replicated --reps
times (twice that at the boundary) at three truths: the finding false at its threshold
(``boundary``), true by a margin and false by a margin (3 standard errors; the populations are
``smooth`` ones of :mod:`guardrl.analysis.calibration`). Printed per rule: how often each
verdict comes out, the interval's coverage of the truth, how often the estimate lies inside its
interval, the power (``reproduced`` when true by the margin), and the false-positive rate on
the run's own per-seed values with their skew and ties (``fpr_boundary_run_skew``, a harsher
test). Then F6a's candidate interval methods side by side, every other rule under each
candidate interval, and the false-positive rate at the boundary for 2 to 10 seeds, which sets
``claims.MIN_SAMPLES``.

Targets: "reproduced" at the boundary at most 5% for every rule; coverage at least 90% at the
two margins. All tables are written to --out as CSV and Markdown.
"""

from __future__ import annotations

import argparse
import logging
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from guardrl.analysis.calibration import SCALED, calibrate
from guardrl.analysis.claims import CLAIMS, MIN_SAMPLES, SHARE_MIN_SAMPLES, rule_samples

ROOT = Path(__file__).resolve().parent
SHAPES = ROOT / "claims_calibration_shapes.npz"
F6A_METHODS = ("percentile", "basic", "BCa", "fisher-z", "fisher-t")
OTHER_METHODS = ("BCa", "percentile", "basic", "t-se")
SWEEP_N = (2, 3, 4, 5, 6, 8, 10)
SHARE_N = (10, 15, 20, 25)
SHARE_METHODS = ("log-t", "log-boot-t")
log = logging.getLogger("claims_calibration")


def run_samples(run: Path) -> dict[str, tuple[np.ndarray, ...]]:
    """The rules' per-seed samples of a run folder of the DAG (``results/<scale>/<variant>``)."""
    episodes = pd.concat([pd.read_csv(p) for p in sorted((run / "eval").glob("*/seed*.csv"))], ignore_index=True)
    value_files = sorted((run / "values").glob("*/seed*.csv"))
    values = pd.concat([pd.read_csv(p) for p in value_files], ignore_index=True) if value_files else None
    traj = run / "tables" / "traj_without_cbf.csv"
    trajectories = pd.read_csv(traj) if traj.exists() else None
    total_steps = int(episodes["step"].max())  # the last evaluation is at T
    got = rule_samples(episodes, values, trajectories, total_steps)
    missing = {k: v for k, v in got.items() if isinstance(v, str)}
    if missing:
        raise SystemExit(f"{run}: the run lacks what these rules need: {missing}")
    return got


def save_shapes(samples: dict[str, tuple[np.ndarray, ...]], path: Path) -> None:
    np.savez_compressed(path, **{f"{cid}__{i}": np.round(np.asarray(a, dtype=float), 6)
                                 for cid, parts in samples.items() for i, a in enumerate(parts)})


def load_shapes(path: Path) -> dict[str, tuple[np.ndarray, ...]]:
    with np.load(path) as data:
        out: dict[str, list] = {}
        for key in sorted(data.files, key=lambda k: (k.split("__")[0], int(k.split("__")[1]))):
            out.setdefault(key.split("__")[0], []).append(data[key])
    return {cid: tuple(parts) for cid, parts in out.items()}


def to_markdown(table: pd.DataFrame, path: Path) -> str:
    text = table.to_markdown(index=False, floatfmt=".3g")
    path.write_text(text + "\n")
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, help="a run folder whose shapes to use (default: the stored laptop run's)")
    parser.add_argument("--save-shapes", action="store_true", help=f"store --run's shapes in {SHAPES.name}")
    parser.add_argument("--reps", type=int, default=500, help="synthetic runs per rule and state")
    parser.add_argument("--sweep-reps", type=int, default=200,
                        help="synthetic runs per rule, state and method (or n) in the method comparison and seed sweep")
    parser.add_argument("--share-reps", type=int, default=2000,
                        help="synthetic runs per n and method at F5's boundary in the share sweep")
    parser.add_argument("--out", type=Path, default=Path("results/calibration"))
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t0 = time.time()
    samples = run_samples(args.run) if args.run else load_shapes(SHAPES)
    if args.save_shapes:
        if not args.run:
            raise SystemExit("--save-shapes needs --run")
        save_shapes(samples, SHAPES)
    args.out.mkdir(parents=True, exist_ok=True)
    sizes = {cid: " + ".join(str(len(a)) for a in parts) for cid, parts in samples.items()}
    log.info("shapes: %s (%s per rule)", args.run or SHAPES.name, ", ".join(f"{k} {v}" for k, v in sizes.items()))

    rows = []
    for claim in tqdm(CLAIMS, desc="rules"):  # the boundary twice as often: its rate is the target
        rows += calibrate(claim, samples[claim.id], reps=2 * args.reps, state_names=("boundary",))
        rows += calibrate(claim, samples[claim.id], reps=args.reps, state_names=("true", "false"))
    long = pd.DataFrame(rows)
    skew = pd.DataFrame([r for c in tqdm(CLAIMS, desc="run's own skew")
                         for r in calibrate(c, samples[c.id], reps=2 * args.reps, state_names=("boundary",),
                                            shape="empirical")])
    pd.concat([long, skew]).to_csv(args.out / "calibration_long.csv", index=False)
    wide = summary(long)
    wide["fpr_boundary_run_skew"] = skew.set_index("id").loc[wide["id"], "judged_reproduced"].to_numpy()
    wide.to_csv(args.out / "calibration.csv", index=False)
    print(f"\n## Per rule ({2 * args.reps} synthetic runs at the boundary, {args.reps} at each margin; "
          "the run's own sample sizes)\n")
    print(to_markdown(wide, args.out / "calibration.md"))

    f6a = next(c for c in CLAIMS if c.id == "F6a")
    f6 = pd.DataFrame([r for m in tqdm(F6A_METHODS, desc="F6a methods")
                       for r in calibrate(f6a, samples["F6a"], reps=args.sweep_reps, method=m)])
    f6.to_csv(args.out / "calibration_f6a.csv", index=False)
    print(f"\n## F6a's candidate intervals ({args.sweep_reps} runs per state; truth: E[r] at the run's seeds)\n")
    print(to_markdown(f6[["method", "state", "truth", "reproduced", "not_reproduced", "inconclusive", "coverage",
                          "estimate_inside"]], args.out / "calibration_f6a.md"))

    others = []
    for claim in tqdm([c for c in CLAIMS if c.kind != "correlation"], desc="methods compared"):
        for m in OTHER_METHODS + (SHARE_METHODS if claim.id in SCALED else ()):
            others += calibrate(claim, samples[claim.id], reps=args.sweep_reps, method=m)
    others = pd.DataFrame(others)
    others.to_csv(args.out / "calibration_methods.csv", index=False)
    cmp = compare(others)
    print(f"\n## Every other rule under each candidate interval ({args.sweep_reps} runs per state): "
          "false-positive rate at the boundary / worst coverage at the two margins\n")
    print(to_markdown(cmp, args.out / "calibration_methods.md"))

    sweep = []
    for claim in tqdm([c for c in CLAIMS if c.unit == "seeds"], desc="seed sweep"):
        for n in SWEEP_N:
            sweep += calibrate(claim, samples[claim.id], reps=args.sweep_reps, n=n, state_names=("boundary",))
    sweep = pd.DataFrame(sweep)
    sweep.to_csv(args.out / "calibration_seeds.csv", index=False)
    grid = sweep.pivot(index="id", columns="n", values="reproduced").reindex([c.id for c in CLAIMS if c.unit == "seeds"])
    grid.columns = [f"n={n}" for n in grid.columns]
    print(f"\n## False-positive rate at the boundary by seeds per method ({args.sweep_reps} runs each)\n")
    print(to_markdown(grid.reset_index(), args.out / "calibration_seeds.md"))
    own = [c.id for c in CLAIMS if c.reproduced_from > MIN_SAMPLES]  # "reproduced" from their own minimum, below
    worst = sweep[~sweep["id"].isin(own)].groupby("n")["reproduced"].max()
    print(f"\nworst false-positive rate by n (every rule but {', '.join(own) or 'none'}): {dict(worst.round(3))}")
    print(f"smallest n from which those rules stay at or under 5%: {_from(worst)} (claims.MIN_SAMPLES = {MIN_SAMPLES})")

    f5 = next(c for c in CLAIMS if c.id == "F5")
    shares = pd.DataFrame([r for m in SHARE_METHODS for n in tqdm(SHARE_N, desc=f"F5 share sweep, {m}")
                           for r in calibrate(f5, samples["F5"], reps=args.share_reps, n=n, method=m,
                                              state_names=("boundary",))])
    shares.to_csv(args.out / "calibration_shares.csv", index=False)
    grid = shares.pivot(index="method", columns="n", values="reproduced")
    grid.columns = [f"n={n}" for n in grid.columns]
    print(f"\n## F5: false-positive rate at the boundary by seeds ({args.share_reps} runs each, smooth shape)\n")
    print(to_markdown(grid.reset_index(), args.out / "calibration_shares.md"))
    rate = shares[shares["method"] == f5.interval].set_index("n")["reproduced"]
    print(f"smallest n from which F5's {f5.interval} stays at or under 5%: {_from(rate)} "
          f"(claims.SHARE_MIN_SAMPLES = {SHARE_MIN_SAMPLES})")

    fpr = wide["fpr_boundary"].max()  # as judged: a rule below its minimum of seeds says no "reproduced"
    cov = wide[["coverage_true", "coverage_false"]].min().min()
    print(f"\ntargets: worst false-positive rate at the boundary {fpr:.3f} (target <= 0.05: "
          f"{'met' if fpr <= 0.05 else 'MISSED'}); worst coverage at the margins {cov:.3f} "
          f"(target >= 0.90: {'met' if cov >= 0.90 else 'MISSED'}); {time.time() - t0:.0f} s")


def _from(rate: pd.Series) -> int | str:
    """The smallest n (index) from which ``rate`` stays at or under 5% at every larger n."""
    ok = [n for n in rate.index if all(rate[m] <= 0.05 for m in rate.index if m >= n)]
    return ok[0] if ok else "none"


def compare(long: pd.DataFrame) -> pd.DataFrame:
    """Per rule, one column per interval method: "FPR / worst margin coverage"."""
    out = {}
    for (cid, method), part in long.groupby(["id", "method"], sort=False):
        by = part.set_index("state")
        cov = by.loc[[s for s in ("true", "false") if np.isfinite(by.loc[s, "truth"])], "coverage"].min()
        out.setdefault(cid, {})[method] = f"{by.loc['boundary', 'reproduced']:.3f} / {cov:.3f}"
    return pd.DataFrame.from_dict(out, orient="index").rename_axis("id").reset_index()


def summary(long: pd.DataFrame) -> pd.DataFrame:
    """One row per rule: FPR at the boundary, coverage at the margins, power, estimate inside."""
    by = long.set_index(["id", "state"])
    rows = []
    for claim in CLAIMS:
        b, t, f = (by.loc[(claim.id, s)] for s in ("boundary", "true", "false"))
        rows.append({"id": claim.id, "interval": claim.interval, "n": int(b["n"]), "reproduced_from": claim.reproduced_from,
                     "fpr_boundary": b["judged_reproduced"], "fpr_interval": b["reproduced"],
                     "coverage_boundary": b["coverage"],
                     "truth_true": t["truth"], "power_true": t.get("judged_reproduced", np.nan),
                     "coverage_true": t.get("coverage", np.nan),
                     "truth_false": f["truth"], "not_reproduced_false": f.get("not_reproduced", np.nan),
                     "coverage_false": f.get("coverage", np.nan),
                     "estimate_inside": long.loc[long["id"] == claim.id, "estimate_inside"].min()})
    return pd.DataFrame(rows)


if __name__ == "__main__":
    main()
