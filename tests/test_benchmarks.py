"""The benchmark scripts' own logic (their figures come from runs, not from tests)."""

from __future__ import annotations

import importlib.util
from datetime import UTC, datetime
from pathlib import Path

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load(name: str):
    """A benchmarks/<name>.py script as a module."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


DRY_RUN = """Job stats:
job                    count
-------------------  -------
train_1                    1
eval_1                     1
total                     12

Reasons:
    output files have to be generated:
"""


def test_timed_run_counts_the_jobs_a_dry_run_plans() -> None:
    timed_run = load("timed_run")
    assert timed_run.jobs_to_run(DRY_RUN) == 12
    assert timed_run.jobs_to_run("Building DAG of jobs...\nNothing to be done (all requested files are present "
                                 "and up to date).\n") == 0


def test_timed_run_table_holds_the_command_and_its_wall_minutes() -> None:
    timed_run = load("timed_run")
    start = datetime(2026, 12, 17, 6, 0, tzinfo=UTC)
    header, _, row = timed_run.wall_table(["results/synth/paper/main_table.csv"],
                                          ["--configfile", "config/one_seed.yaml"], 49, start, 4530.0, "AMD EPYC")
    assert header.split(" | ")[-1] == "wall min |"
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["`snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile "
                     "config/one_seed.yaml`", "49", "AMD EPYC", "2026-12-17 06:00", "2026-12-17 07:15", "75.5"]
