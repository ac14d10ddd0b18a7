"""Rule values: the critic's value grids (facing the obstacle and the goal) at every snapshot."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.values import run_values

setup_logging(snakemake.log[0])
run_values(snakemake.params.run_dir, config_from_params(snakemake.params.cfg)).to_csv(snakemake.output[0], index=False)
