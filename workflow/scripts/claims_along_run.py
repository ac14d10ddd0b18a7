"""Rule claims_along_run: the verdicts at every evaluation step of one run (the rules T does not change)."""
import pandas as pd

from guardrl.analysis.claims import along_run_claims
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
along_run_claims(pd.concat([pd.read_csv(p) for p in snakemake.input.episodes], ignore_index=True), None, None,
                 list(snakemake.params.steps), snakemake.params.total_steps).to_csv(snakemake.output[0], index=False)
