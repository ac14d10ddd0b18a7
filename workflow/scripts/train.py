"""Rule train: one method on one seed (sb3) or a chunk of seeds (vectorized); resumes from checkpoints."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.train import train_seeds

setup_logging(snakemake.log[0], threads=snakemake.threads)
cfg = config_from_params(snakemake.params.cfg)
seeds = [int(s) for s in snakemake.params.seeds]
train_seeds(cfg, snakemake.wildcards.method, seeds, snakemake.params.run_dirs, progress=False,
            command=["snakemake", f"rule {snakemake.rule}", f"method={snakemake.wildcards.method}", f"seeds={seeds}"])
