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
# local disk), so make refuses to start below ENV_MB free there. Wheels fetched from an index lie in TMPDIR
# until the install ends (all of the lock's wheels: 2,991 MB by `pip download`; none where pip finds them on
# local disk, as on this project's machines), so that room is not asked for before the install: a failed
# install prints the free space of both and the fix.
ENV_MB      ?= 6100
DOWNLOAD_MB ?= 3000
SPACE_HINT   = tmp=$${TMPDIR:-/tmp}; \
  echo "make env: pip could not install environment.lock into $(VENV). If it ran out of room: $(VENV) has" \
       "$$(df -Pm $(VENV) | awk 'NR == 2 {print $$4}') MB free and $$tmp $$(df -Pm "$$tmp" | awk 'NR == 2 {print $$4}') MB;" \
       "the install needs about $(ENV_MB) MB in $(VENV), plus up to $(DOWNLOAD_MB) MB in $$tmp for wheels pip" \
       "downloads. Fix: free space there, or point VENV= and TMPDIR= at a disk with room (the same VENV= on" \
       "every make call), and rerun" >&2; exit 1

$(STAMP): environment.lock pyproject.toml
	@test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	@ls -d $(VENV)/lib/python*/site-packages/torch >/dev/null 2>&1 || { \
	  free=$$(df -Pm $(VENV) | awk 'NR == 2 {print $$4}'); \
	  if [ -z "$$free" ]; then \
	    echo "make env: df could not tell the free space of $(VENV); installing anyway" >&2; \
	  elif [ "$$free" -lt "$(ENV_MB)" ]; then \
	    echo "make env: the pinned environment (torch and its CUDA libraries) needs about $(ENV_MB) MB in" \
	         "$(VENV), which has $$free MB free. Fix: free space there, or point VENV= at a disk with room" \
	         "(the same VENV= on every make call)" >&2; \
	    exit 1; \
	  fi; }
	@$(BIN)/python -m pip install -q --disable-pip-version-check --no-cache-dir -r environment.lock \
	  || { $(SPACE_HINT); }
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
