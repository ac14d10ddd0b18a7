"""Rule aggregate_values: one method's critic grids averaged over seeds."""
from guardrl.analysis.derive import value_table
from guardrl.workflow_glue import setup_logging

setup_logging(snakemake.log[0])
value_table(snakemake.input).to_csv(snakemake.output[0], index=False)
