"""Rule budget_sweep_table: every budget variant's claims in one tidy table, by T."""
import pandas as pd

from guardrl.analysis.claims import budget_sweep
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
budgets = dict(snakemake.params.budgets)
budget_sweep({v: pd.read_csv(p) for v, p in zip(budgets, snakemake.input)}, budgets).to_csv(snakemake.output[0],
                                                                                              index=False)
