"""Rule aggregate_eval: per-run means, per-method means with bootstrap CIs, the final summary."""

from guardrl.analysis.aggregate import final_summary, markdown, method_summary, run_means
from guardrl.evaluate import read_episodes
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
runs = run_means(read_episodes(snakemake.input))
runs.to_csv(snakemake.output.runs, index=False)
summary = method_summary(runs)
summary.to_csv(snakemake.output.summary, index=False)
final = final_summary(summary)
final.to_csv(snakemake.output.final, index=False)
with open(snakemake.output.final_md, "w") as f:
    f.write(markdown(final))
