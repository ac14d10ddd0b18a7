"""Figure traj: draws the trajectory table."""
import pandas as pd

from guardrl.pipeline import config_from_params, setup_logging
from guardrl.plots import traj

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
traj.plot(pd.read_csv(snakemake.input[0]), snakemake.output.pdf, goal=cfg.values.goal, obstacle=cfg.values.obstacle,
          obstacle_radius=cfg.env.obstacle_radius, collision_distance=cfg.env.collision_distance,
          goal_radius=cfg.env.goal_radius, half=cfg.env.arena_half_size, scale=snakemake.params.scale)
