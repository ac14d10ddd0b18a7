"""Every figure rule: draws its inputs with ``guardrl.plots.<params.plot>.draw`` (a table in, the figure out)."""
from importlib import import_module

from guardrl.pipeline import config_from_params, setup_logging

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg) if hasattr(snakemake.params, "cfg") else None
import_module(f"guardrl.plots.{snakemake.params.plot}").draw(snakemake, cfg)
