"""Rule export_policy: the final snapshot of the trajectory seed as NumPy arrays (the robot's) and TorchScript."""
from guardrl.deploy import export_numpy_policy, export_policy
from guardrl.pipeline import config_from_params, setup_logging

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
export_numpy_policy(snakemake.params.snapshot, snakemake.output.npz, cfg.env, cfg.cbf, method=snakemake.wildcards.method,
                    seed=int(snakemake.wildcards.seed), steps=cfg.train.total_steps)
export_policy(snakemake.params.snapshot, snakemake.output.pt)
