"""Rule export_policy: the final snapshot of the trajectory seed as a standalone TorchScript file."""
from guardrl.deploy import export_policy
from guardrl.pipeline import setup_logging

setup_logging(snakemake.log[0])
export_policy(snakemake.params.snapshot, snakemake.output[0])
