"""Concatenate tidy tables with the same columns."""
import pandas as pd

from guardrl.workflow_glue import setup_logging

setup_logging(snakemake.log[0])
pd.concat([pd.read_csv(p) for p in snakemake.input], ignore_index=True).to_csv(snakemake.output[0], index=False)
