"""Rule reporting (stage guardrl.stages.reporting): IQM, profiles, learners and the variance split of the final window."""
from pathlib import Path

from guardrl.analysis import reporting
from guardrl.evaluate import read_episodes
from guardrl.workflow_glue import setup_logging
from guardrl.stages import config_of

setup_logging(snakemake.log[0])
cfg = config_of("reporting", snakemake.params.cfg)
episodes = read_episodes(snakemake.input.episodes)
table = reporting.summary(episodes, cfg.train.total_steps)
table.to_csv(snakemake.output.csv, index=False)
Path(snakemake.output.md).write_text(reporting.markdown(table))
reporting.profiles(episodes, cfg.train.total_steps).to_csv(snakemake.output.profiles, index=False)
