# Software of every rule, for `snakemake --sdm conda`: Python 3.11 with g2a's pinned environment.
# Without --sdm conda (the default) jobs use the g2a on PATH, e.g. the .venv that `make run` creates.
# Not tested here (no conda on the machines g2a is built on). Snakemake creates the env from a copy of this
# file under .snakemake/conda/, so the two relative paths below may resolve from the working directory:
# run `--sdm conda` from the repository root (no --directory), and delete .snakemake/conda/ after editing
# environment.lock (the env is keyed by this file's text alone).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../../environment.lock
      - -e ../..
