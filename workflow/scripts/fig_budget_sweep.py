"""Figure budget_sweep: draws the budget-sweep table."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.plots import budget_sweep

setup_logging(snakemake.log[0])
budget_sweep.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, scale=snakemake.params.scale)
