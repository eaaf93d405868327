"""Shared pytest fixtures: tiny data sets in both layouts and their DatasetSpecs."""

from __future__ import annotations

from pathlib import Path

import pytest
from fixtures import fixture_config, make_airs_fixture, make_airsim_fixture
from workflow_helpers import TARGET, snakemake, write_config

from g2a.config import dataset_spec
from g2a.data.spec import DatasetSpec


@pytest.fixture
def airsim_root(tmp_path: Path) -> Path:
    """An AirSim-Drone layout fixture: heights 1, 2, 3 m (car00, uav02, uav03), 4 frames each, test/."""
    return make_airsim_fixture(tmp_path / "airsim")


@pytest.fixture
def airs_root(tmp_path: Path) -> Path:
    """An AIRs-Street layout fixture: uav01 (3 labelled), uav02/uav03 (4 unlabelled, 2 evaluation frames)."""
    return make_airs_fixture(tmp_path / "airs")


@pytest.fixture
def airsim_spec(airsim_root: Path) -> DatasetSpec:
    return dataset_spec(fixture_config(airsim_root, "airsim"), "fixture")


@pytest.fixture
def airs_spec(airs_root: Path) -> DatasetSpec:
    return dataset_spec(fixture_config(airs_root, "airs"), "fixture")


@pytest.fixture(scope="session")
def tiny_chain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A workdir where the 4-height chain (results/synth/eval_N4.csv) ran once on the tiny config, one thread a
    job; shared by the workflow tests and the paper target, so copy it (workflow_helpers.copy_run) to change it."""
    workdir = tmp_path_factory.mktemp("chain")
    write_config(workdir)
    snakemake(workdir, TARGET)
    return workdir


def pytest_terminal_summary(terminalreporter) -> None:
    """The fault campaign's counts (tests/test_faults.py), when it ran."""
    import sys

    counts = getattr(sys.modules.get("test_faults"), "COUNTS", None)
    if counts and any(counts.values()):
        terminalreporter.write_sep("-", "fault campaign (issue #6)")
        for key, value in counts.items():
            terminalreporter.write_line(f"{key:<26} {value}")
