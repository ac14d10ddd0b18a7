"""Rule claims_along_run: the verdicts at every evaluation step of one run (the rules T does not change)."""

from guardrl.analysis.claims import along_run_claims
from guardrl.evaluate import read_episodes
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
along_run_claims(read_episodes(snakemake.input.episodes), None, None,
                 list(snakemake.params.steps), snakemake.params.total_steps).to_csv(snakemake.output[0], index=False)
