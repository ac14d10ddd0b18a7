"""Calibration of the verdict machinery on synthetic runs of known truth (SPEC section 6).

    python bench/claims_calibration.py [--run results/laptop/base ...] [--reps 10000] [--out results/calibration]

For every one of the 17 rules, synthetic per-seed data with real runs' per-seed spreads, at the
truths of :mod:`guardrl.analysis.calibration`. The reference runs are every stored set of shapes
(``bench/calibration_shapes/<name>.npz``, each the claims rule's ``claims_samples.npz`` of one
published run), or the runs given by ``--run`` (repeatable); ``--save-shapes NAME`` stores the one
``--run`` as ``<NAME>.npz``. Every population below is drawn for each reference run, and a rule is
held to the worst of them: a rule chosen on one run's skew must hold on the next run's too. A run
that lacks some rules' samples (the budget sweep trains two methods) holds the rules it has: each
rule is drawn from the runs that hold it, and one that no run holds is not drawn (the summary
says so; ``claims.CLAIMS`` is compared with a choice only where every rule was drawn).

1. **Where each rule decides** (the targets): the boundary rate of "reproduced" as judged, at the
   rule's own ``reproduced_from`` and at the run's n (where the rule may say "reproduced" there),
   on every population of every reference run: ``smooth`` (normal, or gamma for a share),
   ``empirical`` (the run's own per-seed values, their skew and ties), and for a share (F5, F7) gamma at the low and high end
   of the bootstrap range of the run's CV; for F8 the run's per-policy rates and one rate for all.
   --reps runs per cell (F6a: --map-reps), each rate's one-sided 95% Clopper-Pearson upper bound.
   A cell misses when that bound is above 5%; the script exits 1 if any cell misses.
2. **The choice** of each rule's interval and minimum: every candidate interval (t-se and boot-t for
   means and differences; log-boot-t and log-t for F5; the rule's own for the rest) at n = 5, 10,
   15, 20, 30, 40 (F8: 17, 20, 30, 40 starts) on the same populations (--choice-reps runs each): per rule the smallest n from
   which some candidate's bound stays at or under 5% at every larger n (ties: the candidate listed
   first), which ``claims.CLAIMS`` must follow.
3. Coverage and power at the margins (true or false by 3 standard errors), at the run's n.
4. The family of 17: if every rule sat at its boundary, the chance of at least one false
   "reproduced" (1 - prod(1 - bound), independent rules; and the Bonferroni sum).

All tables are written to --out as CSV and Markdown.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from guardrl.analysis.calibration import SCALED, calibrate, cv_range, upper_bound
from guardrl.analysis.claims import CLAIMS, F8_MIN_STARTS, MIN_SAMPLES, Claim, load_samples, save_samples

ROOT = Path(__file__).resolve().parent
SHAPES = ROOT / "calibration_shapes"
CHOICE_N = (5, 10, 15, 20, 30, 40)
TARGET = 0.05
log = logging.getLogger("claims_calibration")


def run_samples(run: Path) -> dict[str, tuple[np.ndarray, ...]]:
    """The rules' samples of a run folder of the DAG (``results/<scale>/<variant>``): the claims rule's
    ``tables/claims_samples.npz``, made from the configured seeds only (the rule's inputs)."""
    path = run / "tables" / "claims_samples.npz"
    if not path.exists():
        raise SystemExit(f"{path}: not there; `snakemake {path} -c2` makes it (the claims rule)")
    got = load_samples(path)
    if not got:
        raise SystemExit(f"{path}: holds no rule's samples")
    missing = [c.id for c in CLAIMS if c.id not in got]
    if missing:
        log.info("%s holds no samples for %s: those rules are not drawn from it", run, ", ".join(missing))
    return got


def holding(sets: dict[str, dict], claim: Claim) -> dict[str, dict]:
    """The reference runs that hold a rule's samples (none: the rule is not drawn, and the summary
    says so)."""
    return {name: samples for name, samples in sets.items() if claim.id in samples}


def candidates(claim: Claim) -> tuple[str, ...]:
    """The intervals the choice tries for a rule, its own first."""
    if claim.kind in ("mean", "difference") and claim.id not in SCALED:
        return tuple(dict.fromkeys((claim.interval, "t-se", "boot-t")))
    if claim.id == "F5":
        return tuple(dict.fromkeys((claim.interval, "log-boot-t", "log-t")))
    return (claim.interval,)


def populations(claim: Claim, samples: tuple[np.ndarray, ...]) -> list[dict]:
    """The populations a rule is held to on one reference run (keyword arguments of ``calibrate``)."""
    if claim.kind == "correlation":
        return [{"shape": "smooth"}]
    out = [{"shape": "smooth"}, {"shape": "empirical"}]
    if claim.id in SCALED and np.mean(samples[0]) > 0:
        low, _, high = cv_range(samples[0])
        out += [{"shape": "smooth", "cv": low}, {"shape": "smooth", "cv": high}]
    return out


def boundary(claim, samples, n, method, reps, pops) -> list[dict]:
    return [calibrate(claim, samples[claim.id], reps=reps, n=n, method=method, state_names=("boundary",), **p)[0]
            for p in pops]


def run_n(claim: Claim, samples) -> int:
    """A reference run's n for a rule: its smallest group."""
    return min(len(a) for a in samples[claim.id])


def decide_table(sets: dict[str, dict], reps: int, map_reps: int) -> pd.DataFrame:
    """Every rule's boundary rate as judged, at its minimum and at each reference run's n (``sets``:
    name -> that run's samples), on each run's populations."""
    rows = []
    for claim in tqdm(CLAIMS, desc="where each rule decides"):
        r = reps if claim.kind != "correlation" else map_reps
        for name, samples in holding(sets, claim).items():
            n_run = run_n(claim, samples)
            pops = populations(claim, samples[claim.id])
            for n in sorted({claim.reproduced_from, n_run}):
                for row in boundary(claim, samples, n, claim.interval, r, pops):
                    row["run"] = name
                    row["where"] = ("reproduced_from" if n == claim.reproduced_from else "") + \
                                   (" run's n" if n == n_run else "")
                    row["decides"] = n >= claim.reproduced_from
                    row["misses"] = bool(row["decides"] and row["judged_ucb"] > TARGET)
                    rows.append(row)
    return pd.DataFrame(rows)


def choice_table(sets: dict[str, dict], reps: int) -> pd.DataFrame:
    """Every candidate interval of every rule at each n: its worst bound over every reference run's
    populations."""
    rows = []
    for claim in tqdm([c for c in CLAIMS if c.kind != "correlation"], desc="the choice"):
        held = holding(sets, claim)
        pops = {name: populations(claim, samples[claim.id]) for name, samples in held.items()}
        for method in candidates(claim):
            for n in (CHOICE_N if claim.kind != "proportion" else (F8_MIN_STARTS, 20, 30, 40)):
                cells = [dict(c, run=name) for name, samples in held.items()
                         for c in boundary(claim, samples, n, method, reps, pops[name])]
                worst = max(cells, key=_interval_ucb)
                rows.append({"id": claim.id, "method": method, "n": n,
                             "worst_rate": max(c["reproduced"] for c in cells),
                             "worst_ucb": _interval_ucb(worst),
                             "worst_population": f"{worst['shape']}, {worst['run']}"})
    return pd.DataFrame(rows)


def _interval_ucb(cell: dict) -> float:
    """The bound of the interval's own "reproduced" rate (before the rule's minimum)."""
    return upper_bound(int(round(cell["reproduced"] * cell["reps"])), int(cell["reps"]))


def recommend(choice: pd.DataFrame) -> pd.DataFrame:
    """Per rule: the smallest n from which some candidate's bound stays <= 5% at every larger n
    (ties: the candidate tried first), and that candidate."""
    out = []
    for cid, part in choice.groupby("id", sort=False):
        best = None
        for method, rows in part.groupby("method", sort=False):
            rate = rows.set_index("n")["worst_ucb"]
            n = _from(rate)
            if n != "none" and (best is None or n < best[1]):
                best = (method, n)
        out.append({"id": cid, "interval": best[0] if best else "", "reproduced_from": best[1] if best else "none"})
    return pd.DataFrame(out)


def margins_table(sets: dict[str, dict], reps: int, map_reps: int) -> pd.DataFrame:
    rows = []
    for claim in tqdm(CLAIMS, desc="margins"):
        r = reps if claim.kind != "correlation" else map_reps
        for name, samples in holding(sets, claim).items():
            rows += [dict(row, run=name) for row in calibrate(claim, samples[claim.id], reps=r,
                                                              state_names=("true", "false"))]
    return pd.DataFrame(rows)


def family(decide: pd.DataFrame) -> tuple[float, float]:
    """(1 - prod(1 - b), sum b) over the rules, b each rule's worst deciding bound."""
    worst = decide[decide["decides"]].groupby("id")["judged_ucb"].max()
    return float(1 - np.prod(1 - worst)), float(worst.sum())


def save_shapes(samples: dict[str, tuple[np.ndarray, ...]], name: str, folder: Path = SHAPES) -> Path:
    """Store one run's shapes as a reference run ``<folder>/<name>.npz``."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.npz"
    save_samples(samples, path)
    return path


def load_shapes(folder: Path = SHAPES) -> dict[str, dict[str, tuple[np.ndarray, ...]]]:
    """Every stored reference run's shapes, by name (sorted); none stored is an error."""
    paths = sorted(folder.glob("*.npz"))
    if not paths:
        raise SystemExit(f"{folder}: no stored shapes (--run <run folder> --save-shapes <name> stores one)")
    return {p.stem: load_samples(p) for p in paths}


def to_markdown(table: pd.DataFrame, path: Path) -> str:
    text = table.to_markdown(index=False, floatfmt=".3g")
    path.write_text(text + "\n")
    return text


def _from(rate: pd.Series) -> int | str:
    """The smallest n (index) from which ``rate`` stays at or under 5% at every larger n."""
    ok = [n for n in rate.index if all(rate[m] <= TARGET for m in rate.index if m >= n)]
    return ok[0] if ok else "none"


def summary(decide: pd.DataFrame, margins: pd.DataFrame) -> pd.DataFrame:
    """One row per rule: its deciding cells' worst bound (and where), coverage and power at the margins."""
    rows = []
    for claim in CLAIMS:
        if decide.empty or not (decide["id"] == claim.id).any():
            rows.append({"id": claim.id, "interval": claim.interval, "reproduced_from": claim.reproduced_from,
                         "at": "not drawn: no run holds its samples", "met": None})
            continue
        d = decide[(decide["id"] == claim.id) & decide["decides"]]
        worst = d.loc[d["judged_ucb"].idxmax()] if len(d) else None
        m = margins[margins["id"] == claim.id]
        true, false = (m[m["state"] == s].min(numeric_only=True) if (m["state"] == s).any()
                       else pd.Series(dtype=float) for s in ("true", "false"))
        rows.append({"id": claim.id, "interval": claim.interval, "reproduced_from": claim.reproduced_from,
                     "worst_rate": np.nan if worst is None else worst["judged_reproduced"],
                     "worst_ucb": np.nan if worst is None else worst["judged_ucb"],
                     "at": "" if worst is None else f"n={int(worst['n'])}, {worst['shape']}"
                           + (f", {worst['run']}" if "run" in worst else ""),
                     "power_true": true.get("judged_reproduced", np.nan), "coverage_true": true.get("coverage", np.nan),
                     "not_reproduced_false": false.get("not_reproduced", np.nan),
                     "coverage_false": false.get("coverage", np.nan),
                     "met": bool(len(d) and (d["judged_ucb"] <= TARGET).all())})
    return pd.DataFrame(rows)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, action="append",
                        help="a run folder whose shapes to use (repeatable; default: every stored reference run's)")
    parser.add_argument("--save-shapes", metavar="NAME", help=f"store the one --run's shapes as {SHAPES.name}/NAME.npz")
    parser.add_argument("--reps", type=int, default=10000, help="synthetic runs per deciding cell")
    parser.add_argument("--map-reps", type=int, default=1000, help="F6a's synthetic runs per cell (maps: slow)")
    parser.add_argument("--choice-reps", type=int, default=4000, help="synthetic runs per cell of the choice")
    parser.add_argument("--margin-reps", type=int, default=1000, help="synthetic runs per margin state")
    parser.add_argument("--no-choice", action="store_true", help="skip the choice (the targets only)")
    parser.add_argument("--out", type=Path, default=Path("results/calibration"))
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t0 = time.time()
    if args.save_shapes and len(args.run or ()) != 1:
        raise SystemExit("--save-shapes needs exactly one --run")
    sets = {str(run): run_samples(run) for run in args.run} if args.run else load_shapes(SHAPES)
    if args.save_shapes:
        log.info("stored %s", save_shapes(next(iter(sets.values())), args.save_shapes))
    args.out.mkdir(parents=True, exist_ok=True)
    for name, samples in sets.items():
        sizes = {cid: " + ".join(str(len(a)) for a in parts[:1 if cid == "F8" else None]) for cid, parts in samples.items()}
        log.info("shapes: %s (%s per rule)", name, ", ".join(f"{k} {v}" for k, v in sizes.items()))

    decide = decide_table(sets, args.reps, args.map_reps)
    if decide.empty:
        raise SystemExit(f"no rule's samples in {', '.join(sets)}")
    decide.to_csv(args.out / "calibration_decides.csv", index=False)
    margins = margins_table(sets, args.margin_reps, max(100, args.map_reps // 4))
    margins.to_csv(args.out / "calibration_margins.csv", index=False)
    wide = summary(decide, margins)
    wide.to_csv(args.out / "calibration.csv", index=False)
    print(f"\n## Where each rule decides ({args.reps} synthetic runs a cell, F6a {args.map_reps}): the worst "
          "boundary rate of \"reproduced\" as judged, its 95% upper bound, and where\n")
    print(to_markdown(wide, args.out / "calibration.md"))
    cells = decide[["id", "interval" if "interval" in decide else "method", "n", "where", "run", "shape", "reps",
                    "reproduced", "judged_reproduced", "judged_ucb", "decides", "misses"]]
    to_markdown(cells, args.out / "calibration_cells.md")

    if not args.no_choice:
        choice = choice_table(sets, args.choice_reps)
        choice.to_csv(args.out / "calibration_choice.csv", index=False)
        grid = choice.pivot_table(index=["id", "method"], columns="n", values="worst_ucb", sort=False)
        grid.columns = [f"n={n}" for n in grid.columns]
        print(f"\n## The choice ({args.choice_reps} runs a cell): the worst upper bound over the populations of "
              "the interval's boundary rate, by seeds per method\n")
        print(to_markdown(grid.reset_index(), args.out / "calibration_choice.md"))
        rec = recommend(choice)
        print("\n" + to_markdown(rec, args.out / "calibration_recommended.md"))
        by = {c.id: c for c in CLAIMS}
        differ = [f"{r.id}: {r.interval} from {r.reproduced_from} (CLAIMS: {by[r.id].interval} from "
                  f"{by[r.id].reproduced_from})" for r in rec.itertuples()
                  if (r.interval, r.reproduced_from) != (by[r.id].interval, max(by[r.id].reproduced_from, MIN_SAMPLES))]
        print("\nCLAIMS follow the choice" if not differ else "\nCLAIMS differ from the choice: " + "; ".join(differ))
        undrawn = [c.id for c in CLAIMS if c.kind != "correlation" and c.id not in set(rec["id"])]
        if undrawn:
            print(f"  (on the rules drawn only: no run holds {', '.join(undrawn)})")

    fwer, bonferroni = family(decide)
    print(f"\nfamily of {decide['id'].nunique()}: if every rule sat at its boundary, P(at least one false \"reproduced\") "
          f"<= {fwer:.3f} (independent rules; Bonferroni sum {bonferroni:.3f})")
    missed = decide[decide["misses"]]
    cov = margins["coverage"].min()
    print(f"targets: {len(missed)} deciding cells above {TARGET:.0%} (upper bound); worst coverage at the margins "
          f"{cov:.3f}; {time.time() - t0:.0f} s")
    for r in missed.itertuples():
        print(f"  MISSED {r.id} n={r.n} {r.shape} ({r.run}): {r.judged_reproduced:.4f} (bound {r.judged_ucb:.4f})")
    return 1 if len(missed) else 0


if __name__ == "__main__":
    sys.exit(main())
