# guardrl: the paper's pipeline. Pick a scale with --config scale=NAME (laptop by default):
#   snakemake -c2                                    every figure and table of the laptop scale
#   snakemake figures/value_func.pdf -c2             only what that figure needs
#   snakemake --profile workflow/profiles/slurm --config scale=paper
from pathlib import Path

from snakemake.utils import min_version, validate

min_version("9.0")

SCALES = sorted(p.stem for p in Path("workflow/config").glob("*.yaml"))
if config.get("scale", "laptop") not in SCALES:
    raise ValueError(f"unknown scale {config['scale']!r}; expected one of {SCALES} (workflow/config/*.yaml)")


configfile: f"workflow/config/{config.get('scale', 'laptop')}.yaml"


validate(config, "src/guardrl/schemas/config.schema.yaml")


include: "workflow/rules/common.smk"


wildcard_constraints:
    method="|".join(METHOD_NAMES),
    seed=r"\d+",


include: "workflow/rules/train.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/figures.smk"
include: "workflow/rules/claims.smk"


rule all:
    input:
        FIGURES,
        TABLES,
    default_target: True
