"""Rule ablation_table: per swept key, variant and method, the final-window metrics and the QP's behaviour."""
from pathlib import Path

import pandas as pd

from guardrl.analysis.ablation import ablation_table, markdown
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
variants = snakemake.params.variants
per = len(snakemake.input) // len(variants)  # the input lists each variant's evaluations in turn
episodes = {v: pd.concat([pd.read_csv(p) for p in snakemake.input[i * per:(i + 1) * per]], ignore_index=True)
            for i, v in enumerate(variants)}
table = ablation_table(episodes, snakemake.params.sweeps, snakemake.params.total_steps)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(markdown(table))
