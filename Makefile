# g2a: two set-up-and-go commands (README): `make run` and `make test`.
# Both create the pinned environment in .venv on first use (a few minutes) and reuse it afterwards.

PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.g2a-installed
CONFIG ?= config/config.yaml

.PHONY: env run test lint lock readme clean-env

env: $(STAMP)

# Room the first install needs. The pinned torch is a CUDA build (what a GPU user gets from PyPI too):
# .venv takes 5,927 MB after an install into an empty venv (6,036 MB more in use at its peak, wheels from
# local disk); wheels fetched from an index first lie in TMPDIR until the install ends (the lock's wheels:
# 2,991 MB by `pip download`), and are not kept in pip's cache (--no-cache-dir). DOWNLOAD_MB=0 where pip
# finds every wheel on local disk.
ENV_MB      ?= 6100
DOWNLOAD_MB ?= 3000

$(STAMP): environment.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@ls -d $(VENV)/lib/python*/site-packages/torch >/dev/null 2>&1 || { \
	  tmp=$${TMPDIR:-/tmp}; \
	  free=$$(df -Pm $(VENV) | awk 'NR == 2 {print $$4}'); tmp_free=$$(df -Pm "$$tmp" | awk 'NR == 2 {print $$4}'); \
	  need=$(ENV_MB); tmp_need=$(DOWNLOAD_MB); \
	  if [ "$$(df -P $(VENV) | awk 'NR == 2 {print $$1}')" = "$$(df -P "$$tmp" | awk 'NR == 2 {print $$1}')" ]; then \
	    need=$$((need + tmp_need)); tmp_need=0; \
	  fi; \
	  if [ -z "$$free" ] || [ -z "$$tmp_free" ]; then \
	    echo "make env: df could not tell the free space of $(VENV) or $$tmp; installing anyway" >&2; \
	  elif [ "$$free" -lt "$$need" ] || [ "$$tmp_free" -lt "$$tmp_need" ]; then \
	    echo "make env: the pinned environment (torch and its CUDA libraries) needs about $(ENV_MB) MB in" \
	         "$(VENV) and $(DOWNLOAD_MB) MB of downloads in $$tmp ($$need MB where they share a file system);" \
	         "$(VENV) has $$free MB free, $$tmp $$tmp_free MB. Fix: free space there, or point VENV= and" \
	         "TMPDIR= at a disk with room (the same VENV= on every make call); DOWNLOAD_MB=0 where pip finds" \
	         "every wheel on local disk" >&2; \
	    exit 1; \
	  fi; }
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-cache-dir -r environment.lock
	$(BIN)/python -m pip install -q --disable-pip-version-check --no-deps --no-build-isolation -e .
	@touch $@

# The main job on the embedded default: synthetic street -> frame stores -> the 10-height chain -> report.
run: env
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/snakemake --profile profiles/default --configfile $(CONFIG)
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/snakemake --profile profiles/default --configfile $(CONFIG) \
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
	PATH="$(abspath $(BIN)):$$PATH" bash docs/make_tables.sh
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
