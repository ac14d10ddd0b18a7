"""Rule ablation_table: per swept key, variant and method, the final-window metrics and the QP's behaviour."""
from pathlib import Path


from guardrl.analysis.ablation import ablation_table, markdown
from guardrl.evaluate import read_episodes
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
variants = snakemake.params.variants
per = len(snakemake.input) // len(variants)  # the input lists each variant's evaluations in turn
episodes = {v: read_episodes(snakemake.input[i * per:(i + 1) * per])
            for i, v in enumerate(variants)}
table = ablation_table(episodes, snakemake.params.sweeps, snakemake.params.total_steps)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(markdown(table))
