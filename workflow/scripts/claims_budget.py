"""Rule claims_budget: the verdicts at every evaluation step, as if training had stopped there."""
import pandas as pd

from guardrl.analysis.claims import budget_claims
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
inp = snakemake.input
budget_claims(pd.concat([pd.read_csv(p) for p in inp.episodes], ignore_index=True),
              pd.concat([pd.read_csv(p) for p in inp.values], ignore_index=True) if inp.values else None,
              pd.read_csv(inp.traj), list(snakemake.params.steps), snakemake.params.total_steps).to_csv(
    snakemake.output[0], index=False)
