"""Calibration of the verdicts, round three: both errors at every rule's boundary, on declared populations.

    python bench/claims_calibration.py [--run results/laptop/base ...] [--reps 10000] [--out results/calibration]

For every rule, synthetic runs whose statistic's truth sits exactly at the rule's threshold, drawn
from every population declared for the rule's statistic type (:mod:`guardrl.analysis.populations`:
smooth, mixtures of learning and failing seeds, point masses at the caps, lognormal and
zero-inflated shares) and from every reference run's own values (``bench/calibration_shapes/
<name>.npz``, each the claims rule's ``claims_samples.npz`` of one published run, or the runs
given by ``--run``; ``--save-shapes NAME`` stores the one ``--run``). At the boundary the finding
is false, so a "reproduced" is one error; it is also as near true as a population can be, so a
"not reproduced" is the other. Both are held to 5% (the one-sided 95% Clopper-Pearson upper bound
of the rate over the synthetic runs), on the worst population.

1. **The choice** of each rule's interval and minimums: every candidate interval (betting for the
   w/ CBF returns; t-se and boot-t for the other means and differences; log-boot-t and log-t for
   F5) at n = 5, 10, 15, 20, 30, 40 (F8: 17, 20, 30, 40 starts), --choice-reps runs a cell: per
   rule and candidate, the smallest n from which the false-"reproduced" bound stays at or under 5%
   at every larger n (``reproduced_from``), the same for "not reproduced" (``not_reproduced_from``);
   the candidate with the smaller larger minimum (ties: the smaller sum, then the one listed first).
   ``claims.CLAIMS`` must follow it.
2. **The targets**: each rule as ``claims.CLAIMS`` states it, at each minimum and at twice it, on
   every population (--reps runs a cell; F6a --map-reps): both errors as judged. The script exits 1
   if any cell's bound is above 5%.
3. **The family**: the Bonferroni bound on P(at least one false "reproduced") over the rules judged
   together, if every one sat at its boundary (the sum of their bounds): valid under any
   dependence between rules that share their runs.

All tables are written to --out as CSV and Markdown.
"""

from __future__ import annotations

import argparse
import logging
import zlib
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from guardrl.analysis.calibration import SCALED, calibrate, upper_bound
from guardrl.analysis.claims import (CLAIMS, F8_MIN_STARTS, MIN_SAMPLES, NEVER, Claim, load_samples, rule_intervals,
                                     save_samples, verdicts)
from guardrl.analysis.populations import Declared, declared, reference, statistic_type

ROOT = Path(__file__).resolve().parent
#: Each rule's place in ``claims.CLAIMS`` (its synthetic runs' seed, whichever rules a call draws).
RULE_INDEX = {c.id: i for i, c in enumerate(CLAIMS)}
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
    """The reference runs that hold a rule's samples."""
    return {name: samples for name, samples in sets.items() if claim.id in samples}


def candidates(claim: Claim) -> tuple[str, ...]:
    """The intervals the choice tries for a rule: betting first where the rule states a range (valid
    for any distribution on it), then the bootstrap ones."""
    if claim.bounds is not None and claim.kind in ("mean", "difference") and claim.id not in SCALED:
        if np.isfinite(claim.bounds[0]) and np.isfinite(claim.bounds[1]) and statistic_type(claim) == "bounded":
            return ("betting",)
        if claim.kind == "mean" and statistic_type(claim) == "capped":
            return ("betting", "t-se", "boot-t")
    if claim.kind in ("mean", "difference") and claim.id not in SCALED:
        return ("t-se", "boot-t")
    if claim.id == "F5":
        return tuple(dict.fromkeys((claim.interval, "log-boot-t", "log-t")))
    return (claim.interval,)


def population_set(claim: Claim, sets: dict[str, dict]) -> list[Declared]:
    """A rule's populations at its boundary: the declared ones, then each reference run's own."""
    return declared(claim) + [reference(claim, samples[claim.id], name) for name, samples in holding(sets, claim).items()]


def errors(claim: Claim, pop: Declared, n: int, method: str | None, reps: int, seed: int = 0, chunk: int = 500) -> dict:
    """Both error rates at the rule's boundary over ``reps`` synthetic runs of ``n`` seeds per method
    from ``pop``: "reproduced" and "not reproduced", and their upper bounds; both ends by ``method``
    (None: the rule's own ends)."""
    # seeded by the rule's place among all rules (not among --rules'): a subset reruns the same cells
    rng = np.random.default_rng([seed, RULE_INDEX.get(claim.id, 99), n, zlib.crc32(pop.name.encode())])
    said = {"reproduced": 0, "not reproduced": 0}
    for start in range(0, reps, chunk):
        drawn = pop.draw(rng, (min(chunk, reps - start), n))
        low, high = rule_intervals(claim, drawn, seed=start, methods=(method, method) if method else None)
        v = verdicts(claim.side, claim.threshold, low, high)
        for key in said:
            said[key] += int((v == key).sum())
    return {"id": claim.id, "method": method or " / ".join(dict.fromkeys(claim.end_methods())), "n": n,
            "population": pop.name, "reps": reps,
            "reproduced": said["reproduced"] / reps, "reproduced_ucb": upper_bound(said["reproduced"], reps),
            "not_reproduced": said["not reproduced"] / reps,
            "not_reproduced_ucb": upper_bound(said["not reproduced"], reps)}


def _special(claim: Claim, sets: dict[str, dict], n: int, method: str, reps: int) -> list[dict]:
    """F6a (the reference runs' maps) and F8 (starts) through ``calibrate``'s own populations."""
    rows = []
    for name, samples in holding(sets, claim).items():
        shapes = ("smooth",) if claim.kind == "correlation" else ("smooth", "empirical")
        for shape in shapes:
            (cell,) = calibrate(claim, samples[claim.id], reps=reps, n=n, method=method, state_names=("boundary",),
                                shape=shape)
            k_yes, k_no = int(round(cell["reproduced"] * reps)), int(round(cell["not_reproduced"] * reps))
            rows.append({"id": claim.id, "method": method, "n": n, "population": f"{shape}, {name}", "reps": reps,
                         "reproduced": cell["reproduced"], "reproduced_ucb": upper_bound(k_yes, reps),
                         "not_reproduced": cell["not_reproduced"], "not_reproduced_ucb": upper_bound(k_no, reps)})
    return rows


def cells(claim: Claim, sets: dict[str, dict], n: int, method: str | None, reps: int) -> list[dict]:
    """Both errors of one rule, interval (None: the rule's own ends) and n on every population of the rule."""
    if claim.kind in ("correlation", "proportion"):
        return _special(claim, sets, n, method or claim.interval, reps)
    return [errors(claim, pop, n, method, reps) for pop in population_set(claim, sets)]


def choice_n(claim: Claim) -> tuple[int, ...]:
    if claim.kind == "correlation":
        return CHOICE_N[:4]  # the maps are slow: 5 to 20 seeds
    return CHOICE_N if claim.kind != "proportion" else (F8_MIN_STARTS, 20, 30, 40)


def choice_table(sets: dict[str, dict], reps: int, map_reps: int | None = None) -> pd.DataFrame:
    """Every candidate interval of every rule at each n: its worst bound of each error over the
    populations (F6a's maps with ``map_reps`` runs a cell)."""
    rows = []
    for claim in tqdm(list(CLAIMS), desc="the choice"):
        if claim.kind == "correlation":
            reps_ = map_reps or reps
        else:
            reps_ = reps
        for method in candidates(claim):
            for n in choice_n(claim):
                got = cells(claim, sets, n, method, reps_)
                if not got:
                    continue
                yes, no = max(got, key=lambda c: c["reproduced_ucb"]), max(got, key=lambda c: c["not_reproduced_ucb"])
                rows.append({"id": claim.id, "method": method, "n": n, "populations": len(got),
                             "worst_reproduced_ucb": yes["reproduced_ucb"], "at_reproduced": yes["population"],
                             "worst_not_reproduced_ucb": no["not_reproduced_ucb"], "at_not_reproduced": no["population"]})
    return pd.DataFrame(rows)


def _open_end(claim: Claim, method: str, direction: str) -> bool:
    """Whether ``method`` leaves the end that says ``direction`` open by construction (the betting
    bound on the side its range does not bound): such an end never decides, so it is not chosen."""
    if method != "betting" or claim.bounds is None:
        return False
    lower_end = (direction == "reproduced") == (claim.side == ">")
    return not np.isfinite(claim.bounds[0] if lower_end else claim.bounds[1])


def recommend(choice: pd.DataFrame, claims: dict[str, Claim] | None = None) -> pd.DataFrame:
    """Per rule and end: among the candidates that can decide there, the smallest n from which that
    error's bound stays <= 5% at every larger n, and that candidate (ties: the one tried first);
    where none holds within the seeds tried, :data:`claims.NEVER` (the end never decides) and the
    first candidate."""
    claims = claims or {c.id: c for c in CLAIMS}
    out = []
    for cid, part in choice.groupby("id", sort=False):
        row = {"id": cid}
        for direction, column, key in (("reproduced", "worst_reproduced_ucb", "interval"),
                                       ("not reproduced", "worst_not_reproduced_ucb", "refute_interval")):
            best, first = None, None
            for method, rows in part.groupby("method", sort=False):
                if cid in claims and _open_end(claims[cid], method, direction):
                    continue
                first = first or method
                n = _from(rows.set_index("n")[column])
                if n != "none" and (best is None or n < best[1]):
                    best = (method, n)
            row[key] = best[0] if best else first
            row["reproduced_from" if direction == "reproduced" else "not_reproduced_from"] = best[1] if best else NEVER
        out.append(row)
    return pd.DataFrame(out, columns=["id", "interval", "reproduced_from", "refute_interval", "not_reproduced_from"])


def decide_table(sets: dict[str, dict], reps: int, map_reps: int) -> pd.DataFrame:
    """Every rule as CLAIMS states it, at each of its minimums and twice it, on every population:
    both errors as judged (none below the rule's minimum for that verdict)."""
    rows = []
    for claim in tqdm(CLAIMS, desc="the targets"):
        r = reps if claim.kind != "correlation" else map_reps
        at = {claim.reproduced_from: "reproduced_from", 2 * claim.reproduced_from: "2 x reproduced_from",
              claim.not_reproduced_from: "not_reproduced_from", 2 * claim.not_reproduced_from: "2 x not_reproduced_from"}
        for n in sorted(at):
            if n >= NEVER:
                continue
            for cell in cells(claim, sets, max(n, MIN_SAMPLES), None, r):
                yes_judged = n >= claim.reproduced_from
                no_judged = n >= claim.not_reproduced_from
                cell.update(where=", ".join(v for k, v in at.items() if k == n),
                            judged_reproduced_ucb=cell["reproduced_ucb"] if yes_judged else 0.0,
                            judged_not_reproduced_ucb=cell["not_reproduced_ucb"] if no_judged else 0.0)
                cell["misses"] = bool(max(cell["judged_reproduced_ucb"], cell["judged_not_reproduced_ucb"]) > TARGET)
                rows.append(cell)
    return pd.DataFrame(rows)


def summary(decide: pd.DataFrame) -> pd.DataFrame:
    """One row per rule: its worst bound of each error over the target cells, and where."""
    rows = []
    for claim in CLAIMS:
        d = decide[decide["id"] == claim.id] if not decide.empty else decide
        if d.empty:
            rows.append({"id": claim.id, "interval": claim.interval, "reproduced_from": claim.reproduced_from,
                         "not_reproduced_from": claim.not_reproduced_from, "at": "not drawn: no population",
                         "met": None})
            continue
        yes, no = d.loc[d["judged_reproduced_ucb"].idxmax()], d.loc[d["judged_not_reproduced_ucb"].idxmax()]
        rows.append({"id": claim.id, "interval": " / ".join(dict.fromkeys(claim.ends())),
                     "reproduced_from": claim.reproduced_from,
                     "not_reproduced_from": claim.not_reproduced_from, "populations": d["population"].nunique(),
                     "false_reproduced_ucb": yes["judged_reproduced_ucb"],
                     "at": f"n={int(yes['n'])}, {yes['population']}",
                     "false_not_reproduced_ucb": no["judged_not_reproduced_ucb"],
                     "at_not": f"n={int(no['n'])}, {no['population']}",
                     "met": bool(not d["misses"].any())})
    return pd.DataFrame(rows)


def family(decide: pd.DataFrame, ids: tuple[str, ...] | None = None) -> float:
    """The Bonferroni bound on P(at least one false "reproduced") among ``ids`` (every rule by
    default) if each sat at its boundary: the sum of their worst bounds (any dependence)."""
    worst = decide.groupby("id")["judged_reproduced_ucb"].max()
    return float(worst[list(ids)].sum() if ids else worst.sum())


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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, action="append",
                        help="a run folder whose shapes to use (repeatable; default: every stored reference run's)")
    parser.add_argument("--save-shapes", metavar="NAME", help=f"store the one --run's shapes as {SHAPES.name}/NAME.npz")
    parser.add_argument("--reps", type=int, default=10000, help="synthetic runs per target cell")
    parser.add_argument("--map-reps", type=int, default=500, help="F6a's synthetic runs per cell (maps: slow)")
    parser.add_argument("--choice-reps", type=int, default=2000, help="synthetic runs per cell of the choice")
    parser.add_argument("--no-choice", action="store_true", help="skip the choice (the targets only)")
    parser.add_argument("--choice-only", action="store_true", help="the choice alone (no targets)")
    parser.add_argument("--rules", help="comma-separated rule ids: only these (default: every rule)")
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
        log.info("shapes: %s (%s)", name, ", ".join(sorted(samples)))

    status = 0
    global CLAIMS
    if args.rules:
        wanted = set(args.rules.split(","))
        unknown = wanted - {c.id for c in CLAIMS}
        if unknown:
            raise SystemExit(f"--rules: no such rule {sorted(unknown)}")
        CLAIMS = tuple(c for c in CLAIMS if c.id in wanted)
    if not args.no_choice:
        choice = choice_table(sets, args.choice_reps, args.map_reps)
        choice.to_csv(args.out / "calibration_choice.csv", index=False)
        print(f"\n## The choice ({args.choice_reps} runs a cell): each error's worst upper bound over the populations\n")
        print(to_markdown(choice, args.out / "calibration_choice.md"))
        rec = recommend(choice)
        print("\n" + to_markdown(rec, args.out / "calibration_recommended.md"))
        by = {c.id: c for c in CLAIMS}
        differ = [f"{r.id}: {r.interval} from {r.reproduced_from}, {r.refute_interval} from {r.not_reproduced_from} "
                  f"(CLAIMS: {by[r.id].ends()[0]} from {by[r.id].reproduced_from}, {by[r.id].ends()[1]} from "
                  f"{by[r.id].not_reproduced_from})" for r in rec.itertuples()
                  if (r.interval, r.reproduced_from, r.refute_interval, r.not_reproduced_from) !=
                  (*by[r.id].ends()[:1], by[r.id].reproduced_from, by[r.id].ends()[1], by[r.id].not_reproduced_from)]
        print("\nCLAIMS follow the choice" if not differ else "\nCLAIMS differ from the choice: " + "; ".join(differ))
        print(f"({time.time() - t0:.0f} s)")
        if args.choice_only:
            return 0

    decide = decide_table(sets, args.reps, args.map_reps)
    decide.to_csv(args.out / "calibration_cells.csv", index=False)
    to_markdown(decide, args.out / "calibration_cells.md")
    wide = summary(decide)
    wide.to_csv(args.out / "calibration.csv", index=False)
    print(f"\n## The targets ({args.reps} synthetic runs a cell, F6a {args.map_reps}): both errors at each rule's "
          "boundary, at its minimums and twice them, the worst upper bound over its populations\n")
    print(to_markdown(wide, args.out / "calibration.md"))
    print(f"\nfamily of {decide['id'].nunique()}: if every rule sat at its boundary, P(at least one false \"reproduced\") "
          f"<= {family(decide):.3f} (Bonferroni: any dependence)")
    missed = decide[decide["misses"]]
    print(f"targets: {len(missed)} of {len(decide)} cells above {TARGET:.0%} (upper bound); {time.time() - t0:.0f} s")
    for r in missed.itertuples():
        print(f"  MISSED {r.id} n={r.n} {r.population}: reproduced {r.judged_reproduced_ucb:.4f}, "
              f"not reproduced {r.judged_not_reproduced_ucb:.4f}")
    return 1 if len(missed) or status else 0


if __name__ == "__main__":
    sys.exit(main())
