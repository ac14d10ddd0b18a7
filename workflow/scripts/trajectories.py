"""Rule trajectories: sim (unicycle) and real (skid-steer plant) runs of the exported policy."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.trajectories import run_trajectories

setup_logging(snakemake.log[0])
run_trajectories(snakemake.params.run_dir, config_from_params(snakemake.params.cfg), snakemake.input.policy,
                 mode=snakemake.wildcards.mode).to_csv(snakemake.output[0], index=False)
