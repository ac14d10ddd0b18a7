"""Rule ablation_table: per swept key, variant and method, the final-window metrics and the QP's behaviour."""
from pathlib import Path


from guardrl.analysis.ablation import ablation_table, markdown
from guardrl.evaluate import read_episodes
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
variants = snakemake.params.variants
per = len(snakemake.input) // len(variants)  # the input lists each variant's evaluations in turn
episodes = {v: read_episodes(snakemake.input[i * per:(i + 1) * per])
            for i, v in enumerate(variants)}
total_steps = {v: config_of("ablation_table", sections).train.total_steps for v, sections in snakemake.params.cfg.items()}
table = ablation_table(episodes, snakemake.params.sweeps, total_steps)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(markdown(table))
