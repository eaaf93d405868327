"""Shared pytest fixtures: tiny data sets in both layouts and their DatasetSpecs."""

from __future__ import annotations

from pathlib import Path

import pytest
from fixtures import fixture_config, make_airs_fixture, make_airsim_fixture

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


def pytest_terminal_summary(terminalreporter) -> None:
    """The fault campaign's counts (tests/test_faults.py), when it ran."""
    import sys

    counts = getattr(sys.modules.get("test_faults"), "COUNTS", None)
    if counts and any(counts.values()):
        terminalreporter.write_sep("-", "fault campaign (issue #6)")
        for key, value in counts.items():
            terminalreporter.write_line(f"{key:<26} {value}")
