"""Rule claims_along_run (stage guardrl.stages.claims_along_run): the verdicts at every evaluation step."""
from guardrl.analysis.claims import along_run_claims
from guardrl.evaluate import read_episodes
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
cfg = config_of("claims_along_run", snakemake.params.cfg)
along_run_claims(read_episodes(snakemake.input.episodes), None, None, cfg.snapshot_steps(),
                 cfg.train.total_steps).to_csv(snakemake.output[0], index=False)
