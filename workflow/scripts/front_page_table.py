"""Rule front_page_table: one rollout of the steering policy under each guardrail (no training)."""
from guardrl.demo import front_page_rollouts
from guardrl.pipeline import config_from_params, setup_logging

setup_logging(snakemake.log[0])
front_page_rollouts(config_from_params(snakemake.params.cfg)).to_csv(snakemake.output[0], index=False)
