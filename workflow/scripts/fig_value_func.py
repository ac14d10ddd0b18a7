"""Figures value_func and value_func_all: draw seed-averaged value grids."""
import pandas as pd

from guardrl.pipeline import config_from_params, setup_logging
from guardrl.plots import value_func

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
values = pd.concat([pd.read_csv(p) for p in snakemake.input], ignore_index=True)
value_func.plot(values, [tuple(p) for p in snakemake.params.panels], snakemake.output.pdf, goal=cfg.values.goal,
                obstacle=cfg.values.obstacle, obstacle_radius=cfg.env.obstacle_radius, goal_radius=cfg.env.goal_radius,
                half=cfg.env.arena_half_size, total_steps=cfg.train.total_steps, scale=snakemake.params.scale,
                columns=snakemake.params.columns)
