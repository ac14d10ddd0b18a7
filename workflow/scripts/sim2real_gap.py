"""Rule sim2real_gap: outcome agreement and paired distance between sim and real runs."""
import pandas as pd

from guardrl.workflow_glue import setup_logging
from guardrl.sim2real import write_gap_table

setup_logging(snakemake.log[0])
write_gap_table(pd.concat([pd.read_csv(p) for p in snakemake.input], ignore_index=True), snakemake.output.csv,
                snakemake.output.md)
