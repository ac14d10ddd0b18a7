"""Rule values (stage guardrl.stages.values): a run's critic value maps."""
from pathlib import Path

from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of
from guardrl.values import run_values

setup_logging(snakemake.log[0])
run_values(Path(snakemake.input[0]).parent, config_of("values", snakemake.params.cfg)).to_csv(snakemake.output[0], index=False)
