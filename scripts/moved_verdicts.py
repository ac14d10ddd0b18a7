"""The verdicts that moved between two publications of a claims table, as a Markdown table.

Usage::

    .venv/bin/python scripts/moved_verdicts.py d004490~1:docs/figures/budget_sweep.csv \
        docs/figures/budget_sweep.csv --was "round two" --now "round three"

``OLD`` and ``NEW`` are paths, or ``REV:PATH`` for a file as a commit holds it: claims tables
(``.csv``), or the ablation's ``claims_by_variant.md`` (its cells carry 3 significant digits and
no interval method). Rows are matched
on ``variant`` (where both tables have one: the budget sweep), ``step`` (the along-run table's
evaluation step) and ``id``; a row is listed where
its verdict changed, with its value, interval and interval method before and after. The count of
rows compared and moved is printed under the table.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def from_by_variant(text: str) -> pd.DataFrame:
    """The rows of a ``claims_by_variant.md`` (``guardrl.analysis.claims.by_variant``: a column per
    variant, each cell "verdict: value [low, high]"), as a claims table keyed by variant and id."""
    lines = [line for line in text.splitlines() if line.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    rows = []
    for line in lines[2:]:
        cells = dict(zip(header, (c.strip() for c in line.strip("|").split("|"))))
        for variant in header[2:]:
            verdict, _, rest = cells[variant].partition(": ")
            value = low = high = float("nan")
            if rest != "n/a":
                number, _, ends = rest.partition(" [")
                value = float(number)  # "inf" and "-inf" included
                if ends != "no interval]":
                    low, high = (float(x) for x in ends.rstrip("]").split(", "))
            rows.append({"variant": variant, "id": cells["id"], "verdict": verdict, "value": value, "ci_low": low,
                         "ci_high": high, "interval": ""})
    return pd.DataFrame(rows)


def read_table(spec: str) -> pd.DataFrame:
    """A claims table (``.csv``, or a ``claims_by_variant.md``) from a path or from ``REV:PATH``
    (git, in this checkout)."""
    if ":" in spec and not Path(spec).exists():
        rev, path = spec.split(":", 1)
        got = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:{path}"], capture_output=True, text=True)
        if got.returncode != 0:
            raise SystemExit(f"{spec}: {got.stderr.strip()}")
        text = got.stdout
    else:
        path, text = spec, Path(spec).read_text()
    return from_by_variant(text) if path.endswith(".md") else pd.read_csv(io.StringIO(text))


def _cell(r: pd.Series) -> str:
    from guardrl.docs import interval_text

    method = "" if pd.isna(r.get("interval")) or r.get("interval") == "" else f" {r['interval']}"
    return f"{r['verdict']}, {interval_text(r)}{method}"


def moved(old: pd.DataFrame, new: pd.DataFrame) -> tuple[pd.DataFrame, int]:
    """(the rows whose verdict moved: keys, old cell, new cell; the number of rows compared)."""
    keys = [k for k in ("variant", "step", "id") if k in old and k in new]
    both = old.merge(new, on=keys, suffixes=("_old", "_new"))
    both = both[(both["verdict_old"] != "not computed") | (both["verdict_new"] != "not computed")]
    rows = []
    for _, r in both.iterrows():
        if r["verdict_old"] != r["verdict_new"]:
            side = {s: pd.Series({c: r.get(f"{c}_{s}") for c in ("verdict", "value", "ci_low", "ci_high", "interval")})
                    for s in ("old", "new")}
            rows.append({**{k: r[k] for k in keys}, "old": _cell(side["old"]), "new": _cell(side["new"])})
    return pd.DataFrame(rows, columns=[*keys, "old", "new"]), len(both)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("old")
    ap.add_argument("new")
    ap.add_argument("--was", default="old", help="the old table's round, for its column's header")
    ap.add_argument("--now", default="new", help="the new table's round")
    args = ap.parse_args(argv)
    table, compared = moved(read_table(args.old), read_table(args.new))
    shown = table.rename(columns={"old": f"before ({args.was})", "new": f"now ({args.now})"})
    print(shown.to_markdown(index=False) if len(shown) else "(no verdict moved)")
    print(f"\n{len(table)} of {compared} verdicts moved.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
