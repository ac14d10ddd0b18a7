"""Rule sim2real_gap: outcome agreement and paired distance between sim and real runs."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.sim2real import gap_table

setup_logging(snakemake.log[0])
gap = gap_table(pd.concat([pd.read_csv(p) for p in snakemake.input], ignore_index=True))
gap.to_csv(snakemake.output.csv, index=False)
with open(snakemake.output.md, "w") as f:
    f.write(gap.to_markdown(index=False, floatfmt=".3f") + "\n")
