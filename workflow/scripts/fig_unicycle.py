"""Figure unicycle: the schematic, from the config's CBFParams."""
from guardrl.pipeline import config_from_params, setup_logging
from guardrl.plots import unicycle

setup_logging(snakemake.log[0])
cfg = config_from_params(snakemake.params.cfg)
unicycle.plot(cfg.cbf, cfg.env, snakemake.output.pdf, scale=snakemake.params.scale)
