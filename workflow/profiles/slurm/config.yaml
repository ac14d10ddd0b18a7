# Snakemake profile for SLURM (snakemake-executor-plugin-slurm, pinned in environment.lock).
#   snakemake --profile workflow/profiles/slurm --config scale=paper
# Site settings come from the command line, not from edits here, e.g.
#   --default-resources slurm_partition=cpu slurm_account=myproject
# Per-rule threads, memory and runtime are in the rules (workflow/rules/*.smk); the train
# rule's runtime scales with train.total_steps (a 5e6-step run needs about 18.5 h on one core
# of a 2-core laptop; the rule asks for 35 h, and twice that on a retry).
executor: slurm
jobs: 100
retries: 1
latency-wait: 60
printshellcmds: true
keep-going: true
default-resources:
  mem_mb: 2000
  runtime: 30
  cpus_per_task: 1
# Keep every job's SLURM log (the plugin deletes successful ones by default).
slurm-keep-successful-logs: true
