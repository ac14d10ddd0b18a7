"""Rule aggregate_eval: per-run means, per-method means with bootstrap CIs, the final summary."""

from guardrl.analysis.aggregate import markdown
from guardrl.analysis.derive import eval_tables
from guardrl.workflow_glue import setup_logging

setup_logging(snakemake.log[0])
runs, summary, final = eval_tables(snakemake.input)
runs.to_csv(snakemake.output.runs, index=False)
summary.to_csv(snakemake.output.summary, index=False)
final.to_csv(snakemake.output.final, index=False)
with open(snakemake.output.final_md, "w") as f:
    f.write(markdown(final))
