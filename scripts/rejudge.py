"""Re-judge a published run from its stored samples, by this checkout's rules (no rerun).

Usage::

    .venv/bin/python scripts/rejudge.py bench/calibration_shapes/laptop_38d781b.npz --total-steps 120000 \
        --out docs/figures --was "round two"

    # the budget sweep's base point: the laptop run's own runs (copied, not retrained), judged on
    # the two methods the sweep trains, its rows put in the sweep's table
    .venv/bin/python scripts/rejudge.py bench/calibration_shapes/laptop_38d781b.npz --total-steps 120000 \
        --out /tmp/base --was "round two" --methods cbf_decay cbf_filter \
        --sweep docs/figures/budget_sweep.csv --variant results/budget/base --replace

Reads the rules' samples (``claims_samples.npz``, as the claims rule stores them; the calibration's
reference runs are those files) and writes ``claims.csv`` and ``claims.md`` under ``--out``, the
Markdown headed "re-judged after the fact" with the round that first judged the run (``--was``).

``--methods``: judge only the rules these methods' runs allow, as a scale that trains fewer
methods than the stored run would (F8 keeps these methods' starts); the others are "not computed".
``--sweep``, with ``--variant results/<scale>/<variant>``: put the rows in that budget-sweep table
(``scripts/publish_variant.py``'s rows, marked re-judged after the fact), refused where a rule's
value differs from the value of the row it replaces: the samples must be that variant's runs.
``--only ID ...``: replace those rules' rows alone (a variant whose stored samples hold only some
rules: the 1e6 run's F2a); the variant's other rows keep their round, and the rules re-judged alone
have no Holm entry (its family is the whole table).

A sample holds seed-level values only: a betting rule's range is checked on them (a seed outside
it voids the rule). The episode-level check (no w/ CBF episode collided) is the claims rule's, on
the run's own tables, and is not made here: re-judge only runs whose published tables show it
held (every w/ CBF row of the laptop and workstation runs: 0.00 collision steps).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from guardrl.analysis.claims import CLAIMS, RULES, SAMPLE_LABELS, claims, load_samples, markdown
from guardrl.methods import method_names

sys.path.insert(0, str(Path(__file__).resolve().parent))
from publish_variant import rules_label, scale_config, sweep_rows, write_sweep  # noqa: E402  (a sibling script)


def needs(cid: str) -> set[str]:
    """The methods a rule's samples come from (named in its samples' labels); F8: none named (every
    method's starts)."""
    return {word for label in SAMPLE_LABELS[cid] for word in label.split() if word in method_names()}


def restricted(samples: dict[str, tuple[np.ndarray, ...]], methods: list[str]) -> dict[str, tuple[np.ndarray, ...] | str]:
    """The samples a run of ``methods`` alone would have: rules needing another method are not
    computed; F8's starts are kept for ``methods`` (its policy codes number the stored run's
    methods in sorted order, as the trajectory table's pivot sorts them)."""
    unknown = sorted(set(methods) - set(method_names()))
    if unknown:
        raise SystemExit(f"--methods: unknown method {unknown[0]!r} (known: {', '.join(method_names())})")
    stored = sorted(set().union(*(needs(cid) for cid in samples)))
    out: dict[str, tuple[np.ndarray, ...] | str] = {}
    for cid, parts in samples.items():
        missing = sorted(needs(cid) - set(methods))
        if missing:
            out[cid] = f"needs {' and '.join(missing)} (not trained at this scale)"
        elif cid == "F8":
            agree, policy = parts
            if int(policy.max()) + 1 != len(stored):
                raise SystemExit(f"F8's samples number {int(policy.max()) + 1} policies, the stored rules name "
                                 f"{len(stored)} methods: cannot tell which starts are whose")
            keep = np.isin(policy, [stored.index(m) for m in methods])
            out[cid] = (agree[keep], pd.factorize(policy[keep])[0].astype(float))
        else:
            out[cid] = parts
    return out


def check_values(old: pd.DataFrame, new: pd.DataFrame, variant: str) -> None:
    """Refuse where a judged rule's value is not the value the published row holds: the samples
    are then not that variant's runs (stored samples carry 6 significant digits)."""
    rows = old[old["variant"] == variant].set_index("id")
    for _, r in new[new["verdict"] != "not computed"].iterrows():
        if r["id"] in rows.index and pd.notna(rows.loc[r["id"], "value"]):
            was = float(rows.loc[r["id"], "value"])
            if not np.isclose(r["value"], was, rtol=1e-5, atol=1e-6):
                raise SystemExit(f"{r['id']}: the samples give {r['value']:.6g}, the published {variant} row "
                                 f"{was:.6g}: these are not that variant's runs")


def only_rows(old: pd.DataFrame, new: pd.DataFrame, variant: str, ids: list[str]) -> pd.DataFrame:
    """The published sweep with only ``ids``'s rows of ``variant`` taken from ``new``: the rest of the
    variant keeps its rows and round. Holm's correction is over a whole table's rules, so a rule
    re-judged alone has no Holm entry, and its note says why."""
    unknown = sorted(set(ids) - set(old.loc[old["variant"] == variant, "id"]))
    if unknown:
        raise SystemExit(f"--only: {variant} has no row {unknown[0]!r}")
    pick = (new["variant"] == variant) & new["id"].isin(ids)
    if (new.loc[pick, "verdict"] == "not computed").any():
        raise SystemExit(f"--only: the stored samples do not hold {', '.join(new.loc[pick & (new['verdict'] == 'not computed'), 'id'])}")
    mine = new[pick].copy()
    mine["holm"] = ""
    mine["note"] = [("; ".join(filter(None, [n if isinstance(n, str) else "", "re-judged alone: no Holm entry, its "
                                            "family is the whole table, whose other rows are the earlier round's"])))
                    for n in mine["note"]]
    kept = old[~((old["variant"] == variant) & old["id"].isin(ids))]
    out = pd.concat([kept, mine], ignore_index=True)
    return out.sort_values(["total_steps", "id"], kind="stable", ignore_index=True)[list(old.columns)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("samples", type=Path)
    parser.add_argument("--total-steps", type=int, required=True, help="the run's T")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--was", required=True, help="the round of the rules that first judged the run")
    parser.add_argument("--methods", nargs="+", help="judge only the rules these methods allow")
    parser.add_argument("--sweep", type=Path, help="the published budget-sweep table to put the rows in")
    parser.add_argument("--variant", type=Path, help="with --sweep: results/<scale>/<variant> the rows are")
    parser.add_argument("--replace", action="store_true", help="with --sweep: replace the variant's rows")
    parser.add_argument("--only", nargs="+", metavar="ID",
                        help="with --sweep: replace these rules' rows alone (the others keep their round)")
    args = parser.parse_args(argv)
    if (args.sweep is None) != (args.variant is None):
        parser.error("--sweep and --variant go together")
    got = load_samples(args.samples)
    samples = {c.id: got.get(c.id, "not in the stored samples") for c in CLAIMS}
    if args.methods:
        samples = {**samples, **restricted(got, args.methods)}
    table = claims(None, None, None, args.total_steps, samples=samples)
    sweep = None
    if args.sweep is not None:  # every check before anything is written
        scale = scale_config(args.variant)
        check_values(pd.read_csv(args.sweep), table, args.variant.name)
        sweep = sweep_rows(args.sweep, scale, args.variant.name, table, args.total_steps, args.replace, was=args.was)
        if args.only:
            sweep = only_rows(pd.read_csv(args.sweep), sweep, args.variant.name, args.only)
    args.out.mkdir(parents=True, exist_ok=True)
    table.assign(rules=rules_label(args.was)).to_csv(args.out / "claims.csv", index=False)
    preface = (f"Judged by the rules of {RULES} (`docs/paper-to-code.md`), **re-judged after the fact**: this run was "
               f"first published under {args.was}, before these rules were fixed; from its stored samples "
               f"(`{args.samples.as_posix()}`).")
    (args.out / "claims.md").write_text(markdown(table, preface=preface))
    if sweep is not None:
        write_sweep(sweep, args.sweep, scale.scale)
        print(f"{args.sweep}: the rows of {args.variant.name}, {rules_label(args.was)}")
    print(markdown(table, preface=preface))
    return 0


if __name__ == "__main__":
    sys.exit(main())
