"""Figure claims_along_run: draws the along-run verdict table."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.plots import claims_along_run

setup_logging(snakemake.log[0])
claims_along_run.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, scale=snakemake.params.scale)
