"""Figure claims_budget: draws the claims-by-budget table."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.plots import claims_budget

setup_logging(snakemake.log[0])
claims_budget.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, scale=snakemake.params.scale)
