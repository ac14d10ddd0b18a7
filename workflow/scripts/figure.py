"""Every figure rule: guardrl.figures.draw, the figure's row, its tables and its stage's config sections."""
from guardrl.figures import draw
from guardrl.workflow_glue import setup_logging

setup_logging(snakemake.log[0])
p = snakemake.params
draw(p.name, list(snakemake.input), snakemake.output.pdf, p.cfg, p.scale)
