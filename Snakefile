# guardrl: the paper's pipeline. Pick a scale with --config scale=NAME (laptop by default):
#   snakemake -c2                                    every figure and table of the laptop scale
#   snakemake figures/value_func.pdf -c2             only what that figure needs
#   snakemake --profile workflow/profiles/slurm --config scale=paper
#   snakemake -c2 --config scale=ablation            the CBF-constant sweep (figures/ablation/)
import re
from pathlib import Path

from snakemake.utils import min_version, validate

from guardrl.config import DEFAULT_SCALE, workflow_config
from guardrl.layout import scale_file

min_version("9.0")

# The scale's file, found from the Snakefile's folder (any working directory works), then the
# --configfile files and --config values over it (a nested or list value read as YAML).
CONFIG_DIR = scale_file(DEFAULT_SCALE, workflow.basedir).parent
SCALES = sorted(p.stem for p in CONFIG_DIR.glob("*.yaml"))
if config.get("scale", DEFAULT_SCALE) not in SCALES:
    raise ValueError(f"unknown scale {config['scale']!r}; expected one of {SCALES} ({CONFIG_DIR}/*.yaml)")
_merged, CONFIG_SOURCE = workflow_config(scale_file(config.get("scale", DEFAULT_SCALE), workflow.basedir),
                                         workflow.config_settings.configfiles, workflow.config_settings.config)
config.clear()
config.update(_merged)


validate(config, "src/guardrl/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"


wildcard_constraints:
    variant="|".join(re.escape(v) for v in VARIANTS),
    method="|".join(METHOD_NAMES),
    seed=r"\d+",
    mode="with_cbf|without_cbf",


include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/claims.smk"
include: "workflow/rules/ablation.smk"
include: "workflow/rules/robot.smk"


rule all:
    input:
        FIGURES,
        TABLES,
    default_target: True
