"""Rule budget_sweep_table: every budget variant's claims in one tidy table, by T."""
import pandas as pd

from guardrl.analysis.claims import budget_sweep
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
budgets = {v: config_of("budget_sweep_table", sections).train.total_steps for v, sections in snakemake.params.cfg.items()}
budget_sweep({v: pd.read_csv(p) for v, p in zip(budgets, snakemake.input)}, budgets).to_csv(snakemake.output[0],
                                                                                              index=False)
