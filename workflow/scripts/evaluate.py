"""Rule evaluate (stage guardrl.stages.evaluate): every snapshot of a run, with and without the CBF."""
from pathlib import Path

from guardrl.evaluate import evaluate_run
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
evaluate_run(Path(snakemake.input[0]).parent, config_of("evaluate", snakemake.params.cfg), progress=False).to_csv(
    snakemake.output[0], index=False)
