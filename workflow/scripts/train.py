"""Rule train: one method on one seed (sb3) or a chunk of seeds (vectorized, jax); resumes from checkpoints.

The job's seeds and run folders come from its outputs (each seed's done.json), and what changes no
number (guardrl.identity.NOT_IN_IDENTITY: the grouping of seeds, the checkpoint interval) from the
workflow's config, not from params: so regrouping seeds or checkpointing more often reruns nothing.
"""
from dataclasses import replace
from pathlib import Path

from guardrl.config import from_dict
from guardrl.identity import NOT_IN_IDENTITY
from guardrl.layout import parse_run_dir
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.train import train_seeds

setup_logging(snakemake.log[0], threads=snakemake.threads)
full = from_dict(dict(snakemake.config), source="workflow config").variant(snakemake.wildcards.variant)
cfg = config_from_params(snakemake.params.cfg)
cfg = replace(cfg, train=replace(cfg.train, **{k: getattr(full.train, k) for k in NOT_IN_IDENTITY["train"]}))
run_dirs = [Path(p).parent for p in snakemake.output]
seeds = [parse_run_dir(d.resolve())["seed"] for d in run_dirs]
train_seeds(cfg, snakemake.wildcards.method, seeds, run_dirs, progress=False,
            command=["snakemake", f"rule {snakemake.rule}", f"method={snakemake.wildcards.method}", f"seeds={seeds}"])
