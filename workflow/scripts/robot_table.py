"""Rule robot_table (stage guardrl.stages.robot_table): the robot's recordings and the gap table."""
from guardrl.workflow_glue import setup_logging
from guardrl.recordings import robot_trajectories
from guardrl.sim2real import write_gap_table
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
cfg = config_of("robot_table", snakemake.params.cfg)
traj = robot_trajectories(snakemake.input.recordings, cfg, dict(zip(snakemake.params.methods, snakemake.input.policies)))
traj.to_csv(snakemake.output.traj, index=False)
write_gap_table(traj, snakemake.output.csv, snakemake.output.md)
