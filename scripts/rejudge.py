"""Re-judge a published run from its stored samples, by this checkout's rules (no rerun).

Usage::

    .venv/bin/python scripts/rejudge.py bench/calibration_shapes/laptop_38d781b.npz --total-steps 120000 \
        --out docs/figures --was "round two"

Reads the rules' samples (``claims_samples.npz``, as the claims rule stores them; the calibration's
reference runs are those files) and writes ``claims.csv`` and ``claims.md`` under ``--out``, the
Markdown headed "re-judged after the fact" with the round that first judged the run (``--was``).
A sample holds seed-level values only: a betting rule's range is checked on them (a seed outside
it voids the rule); the episode-level check (no w/ CBF episode collided) is the claims rule's, on
the run's own tables, and ``--collided RULE`` (repeatable) records where that check failed.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from guardrl.analysis.claims import CLAIMS, RULES, claims, load_samples, markdown


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("samples", type=Path)
    parser.add_argument("--total-steps", type=int, required=True, help="the run's T")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--was", required=True, help="the round of the rules that first judged the run")
    args = parser.parse_args()
    got = load_samples(args.samples)
    samples = {c.id: got.get(c.id, "not in the stored samples") for c in CLAIMS}
    table = claims(None, None, None, args.total_steps, samples=samples)
    args.out.mkdir(parents=True, exist_ok=True)
    table.assign(rules=RULES).to_csv(args.out / "claims.csv", index=False)
    preface = (f"Judged by the rules of {RULES} (`docs/paper-to-code.md`), **re-judged after the fact**: this run was "
               f"first published under {args.was}, before these rules were fixed; from its stored samples "
               f"(`{args.samples.as_posix()}`).")
    (args.out / "claims.md").write_text(markdown(table, preface=preface))
    print(markdown(table, preface=preface))


if __name__ == "__main__":
    main()
