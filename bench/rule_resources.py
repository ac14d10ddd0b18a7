"""Peak memory and wall time of each rule, from Snakemake's own ``benchmark:`` files.

    python bench/rule_resources.py results/<scale>

Every rule writes ``results/<scale>/<variant>/benchmarks/<rule>/...tsv`` (scale-level rules:
``results/<scale>/benchmarks/``; Snakemake measures ``max_rss`` and seconds per job), all variants
counted together. Prints, per rule: jobs, the largest peak RSS (MB) and the longest and
total wall time (s), to size ``mem_mb`` and ``runtime`` on a cluster.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

from guardrl.layout import Layout


def main(results: str) -> None:
    root = Path(results)
    rows = []
    for rule, tsv in Layout(root.name).bench_files(root):
        table = pd.read_csv(tsv, sep="\t")
        rows.append({"rule": rule, "max_rss_mb": pd.to_numeric(table["max_rss"], errors="coerce").max(),
                     "s": table["s"].max()})
    if not rows:
        sys.exit(f"no benchmark files under {root}")
    df = pd.DataFrame(rows).groupby("rule").agg(jobs=("s", "size"), peak_rss_mb=("max_rss_mb", "max"),
                                                longest_s=("s", "max"), total_s=("s", "sum"))
    print(df.round(1).to_markdown())


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "results/smoke")
