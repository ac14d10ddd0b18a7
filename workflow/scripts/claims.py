"""Rule claims (stage guardrl.stages.claims): SPEC section 6's verdicts from stored tables only."""
from pathlib import Path

from guardrl.analysis.claims import markdown, per_seed_table, save_samples
from guardrl.analysis.derive import claims_table
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
total_steps = config_of("claims", snakemake.params.cfg).train.total_steps
inp = snakemake.input
table, samples = claims_table(inp.episodes, inp.values, inp.traj, total_steps)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(markdown(table))
per_seed_table(samples).to_csv(snakemake.output.seeds, index=False)
save_samples(samples, snakemake.output.samples)
