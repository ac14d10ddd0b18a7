"""Rule robot_trajectory_table: recorded runs ("real") beside sim runs from their starts, and their gap."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.recordings import robot_trajectories
from guardrl.sim2real import write_gap_table

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
traj = robot_trajectories(snakemake.input.recordings, cfg, dict(zip(snakemake.params.methods, snakemake.input.policies)))
traj.to_csv(snakemake.output.traj, index=False)
write_gap_table(traj, snakemake.output.csv, snakemake.output.md)
