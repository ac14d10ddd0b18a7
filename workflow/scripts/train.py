"""Rule train (stage guardrl.stages.train): one method on one seed (sb3) or a chunk of seeds (vectorized, jax).

The job's seeds and run folders come from its outputs (each seed's done.json), and what changes no
number (guardrl.identity.NOT_IN_IDENTITY: the grouping of seeds, the checkpoint interval) from the
workflow's config, not from params: so regrouping seeds or checkpointing more often reruns nothing.
"""
from dataclasses import replace
from pathlib import Path

from guardrl.config_loader import from_dict
from guardrl.identity import NOT_IN_IDENTITY
from guardrl.layout import parse_run_dir
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of
from guardrl.train import train_seeds

setup_logging(snakemake.log[0], threads=snakemake.threads)
full = from_dict(dict(snakemake.config), source="workflow config").variant(snakemake.wildcards.variant)
cfg = config_of("train", snakemake.params.cfg)
cfg = replace(cfg, train=replace(cfg.train, **{k: getattr(full.train, k) for k in NOT_IN_IDENTITY["train"]}))
run_dirs = [Path(p).parent for p in snakemake.output]
seeds = [parse_run_dir(d.resolve())["seed"] for d in run_dirs]
train_seeds(cfg, snakemake.wildcards.method, seeds, run_dirs, progress=False,
            command=["snakemake", f"rule {snakemake.rule}", f"method={snakemake.wildcards.method}", f"seeds={seeds}"])
