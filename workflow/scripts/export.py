"""Rule export (stage guardrl.stages.export, module guardrl.export): a run's final policy as NumPy weights and TorchScript."""
from pathlib import Path

from guardrl.run_folder import snapshot_path
from guardrl.export import export_numpy_policy, export_policy
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
cfg = config_of("export", snakemake.params.cfg)
snapshot = str(snapshot_path(Path(snakemake.input[0]).parent, cfg.train.total_steps))
export_numpy_policy(snapshot, snakemake.output.npz, cfg.env, cfg.cbf, method=snakemake.wildcards.method,
                    seed=int(snakemake.wildcards.seed), steps=cfg.train.total_steps)
export_policy(snapshot, snakemake.output.pt)
