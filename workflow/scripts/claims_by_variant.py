"""Rule claims_by_variant: every variant's verdicts on the paper's findings, side by side."""
from pathlib import Path

import pandas as pd

from guardrl.analysis.claims import by_variant
from guardrl.workflow_glue import setup_logging

setup_logging(snakemake.log[0])
tables = {v: pd.read_csv(p) for v, p in zip(snakemake.params.variants, snakemake.input)}
Path(snakemake.output[0]).write_text(by_variant(tables))
