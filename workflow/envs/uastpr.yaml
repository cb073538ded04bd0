# Software of every rule, for `snakemake --sdm conda` on machines with conda/mamba.
# The same hash-pinned lock as the .venv/ set-up (tools/venv.sh); Python 3.11.
# The default run does not use conda: it runs in .venv/ (README.md).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../requirements.lock
