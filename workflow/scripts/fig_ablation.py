"""Figure ablation_<key>: draws the ablation table's rows of one swept key."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.plots import ablation

setup_logging(snakemake.log[0])
ablation.plot(pd.read_csv(snakemake.input[0]), snakemake.wildcards.key, snakemake.output.pdf,
              base_value=snakemake.params.base_value, scale=snakemake.params.scale)
