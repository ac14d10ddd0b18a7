"""Figure front_page: draws the three guardrail rollouts."""
import pandas as pd

from guardrl.pipeline import config_from_params, setup_logging
from guardrl.plots import front_page

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
front_page.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, obstacle_radius=cfg.env.obstacle_radius,
                zone_radius=cfg.cbf.zone_radius, scale=snakemake.params.scale)
