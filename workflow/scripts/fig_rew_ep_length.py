"""Figure rew_ep_length: draws the method summary table."""
import pandas as pd

from guardrl.pipeline import setup_logging
from guardrl.plots import rew_ep_length

setup_logging(snakemake.log[0])
rew_ep_length.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, scale=snakemake.params.scale)
