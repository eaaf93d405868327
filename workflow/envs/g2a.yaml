# Software of every rule, for `snakemake --sdm conda`: Python 3.11 with g2a's pinned environment.
# Without --sdm conda (the default) jobs use the g2a on PATH, e.g. the .venv that `make run` creates.
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../environment.lock
      - -e ../..
