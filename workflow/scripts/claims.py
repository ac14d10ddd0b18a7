"""Rule claims (stage guardrl.stages.claims): SPEC section 6's verdicts from stored tables only."""
from pathlib import Path

import pandas as pd

from guardrl.analysis.claims import claims, markdown, per_seed_table, rule_samples, save_samples
from guardrl.evaluate import read_episodes
from guardrl.pipeline import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
total_steps = config_of("claims", snakemake.params.cfg).train.total_steps
inp = snakemake.input
tables = (read_episodes(inp.episodes),
          pd.concat([pd.read_csv(p) for p in inp.values], ignore_index=True) if inp.values else None,
          pd.read_csv(inp.traj))
samples = rule_samples(*tables, total_steps)  # the configured seeds only: the rule's inputs
table = claims(*tables, total_steps, samples=samples)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(markdown(table))
per_seed_table(samples).to_csv(snakemake.output.seeds, index=False)
save_samples(samples, snakemake.output.samples)
