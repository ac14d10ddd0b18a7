# The software of every rule, for `snakemake --sdm conda`: Python 3.11 plus the exact pins of
# environment.lock (CPU-only torch from PyTorch's CPU index) and guardrl itself.
# Without --sdm conda, rules run in the environment snakemake runs in (scripts/setup-env.sh).
channels:
  - conda-forge
  - nodefaults
dependencies:
  - python=3.11
  - pip
  - pip:
      - --extra-index-url https://download.pytorch.org/whl/cpu
      - -r ../../environment.lock
      - -e ../..
