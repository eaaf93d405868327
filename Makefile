# g2a: two set-up-and-go commands (README): `make run` and `make test`.
# Both create the pinned environment in .venv on first use (a few minutes) and reuse it afterwards.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.g2a-installed
CONFIG ?= config/config.yaml

.PHONY: env run test lint lock readme clean-env

env: $(STAMP)

# The pinned torch is a CUDA build (what a GPU user gets from PyPI too): with its libraries the environment
# takes about 6 GB (an install into an empty venv: 6,036 MB more in use at its peak, 5,927 MB after).
ENV_MB ?= 6100

$(STAMP): environment.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@ls -d $(VENV)/lib/python*/site-packages/torch >/dev/null 2>&1 || { \
	  free=$$(df -Pm $(VENV) | awk 'NR == 2 {print $$4}'); \
	  if [ "$$free" -lt $(ENV_MB) ]; then \
	    echo "make env: $(VENV) needs about $(ENV_MB) MB free for the pinned torch and its CUDA libraries," \
	         "and its file system has $$free MB. Fix: free space there, or put the environment elsewhere" \
	         "with VENV=/path/with/room make ..." >&2; \
	    exit 1; \
	  fi; }
	$(BIN)/python -m pip install -q --disable-pip-version-check -r environment.lock
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# The main job on the embedded default: synthetic street -> frame stores -> the 10-height chain -> report.
run: env
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --profile profiles/default --configfile $(CONFIG)
	PATH="$(CURDIR)/$(BIN):$$PATH" $(BIN)/snakemake --profile profiles/default --configfile $(CONFIG) \
		--report results/synth/report.html
	@echo "report: results/synth/report.html; plot: results/synth/report/miou_vs_height.png"

# One pytest worker a core, each test module on one worker (its module fixtures built once): on 2 cores the
# workflow tests' jobs (mostly imports) and the Slurm test's polling leave a second worker room.
test: env
	$(BIN)/ruff check .
	$(BIN)/python -m pytest --numprocesses auto --dist loadscope

lint: env
	$(BIN)/ruff check .

# Refill the README's generated tables and figures: the current default's (docs/default/, written from
# results/synth/ by docs/make_tables.sh) into their include blocks; docs/default_300/ (N_1 at 800 iterations)
# and docs/default_150/ are earlier defaults', kept.
readme: env
	PATH="$(CURDIR)/$(BIN):$$PATH" bash docs/make_tables.sh
	$(BIN)/g2a readme README.md
	$(BIN)/g2a readme docs/measurements.md
	$(BIN)/g2a readme docs/runs.md

# Regenerate environment.lock from pyproject.toml (every runtime and test dependency, pinned).
lock: env
	@test -x $(BIN)/pip-compile || $(BIN)/python -m pip install -q pip-tools==7.6.2
	$(BIN)/pip-compile -q --extra test --strip-extras --allow-unsafe --no-emit-index-url --no-emit-find-links \
		-o environment.lock pyproject.toml

clean-env:
	rm -rf $(VENV)
