"""Rule train: one (method, seed) with SAC; resumes from the run folder's checkpoint."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.train import train

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
train(cfg, snakemake.wildcards.method, int(snakemake.wildcards.seed), snakemake.params.run_dir, progress=False,
      command=["snakemake", "rule train", f"method={snakemake.wildcards.method}", f"seed={snakemake.wildcards.seed}"])
