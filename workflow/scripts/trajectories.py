"""Rule trajectories (stage guardrl.stages.trajectories): one method's runs, simulated and on the plant."""
from pathlib import Path

from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of
from guardrl.trajectories import run_trajectories

setup_logging(snakemake.log[0])
run_trajectories(Path(snakemake.input.run).parent, config_of("trajectories", snakemake.params.cfg), snakemake.input.policy,
                 mode=snakemake.wildcards.mode).to_csv(snakemake.output[0], index=False)
