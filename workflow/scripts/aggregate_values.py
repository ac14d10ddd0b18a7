"""Rule aggregate_values: one method's critic grids averaged over seeds."""
import pandas as pd

from guardrl.analysis.aggregate import value_means
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
value_means(pd.concat([pd.read_csv(p) for p in snakemake.input], ignore_index=True)).to_csv(
    snakemake.output[0], index=False)
