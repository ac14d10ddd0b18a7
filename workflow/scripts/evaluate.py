"""Rule evaluate: every snapshot of a run, w/ and w/o CBF, one row per episode."""
from guardrl.evaluate import evaluate_run
from guardrl.pipeline import config_from_params, setup_logging

setup_logging(snakemake.log[0])
evaluate_run(snakemake.params.run_dir, config_from_params(snakemake.params.cfg), progress=False).to_csv(
    snakemake.output[0], index=False)
