"""Rule front_page_table (stage guardrl.stages.front_page_table): the guardrails on a hand-written policy."""
from guardrl.front_page import front_page_rollouts
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
front_page_rollouts(config_of("front_page_table", snakemake.params.cfg)).to_csv(snakemake.output[0], index=False)
