"""Shared pytest fixtures: tiny data sets in both layouts and their DatasetSpecs."""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest
from filelock import FileLock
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


# The modules whose fixtures or tests run whole workflows, longest first: collected first, so that pytest-xdist
# (`make test`: --dist loadscope, a module a worker) starts them first and the short modules fill in beside them.
LONG_MODULES = ("test_paper_target", "test_slurm", "test_faults", "test_workflow", "test_distributed")


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Put LONG_MODULES' tests first, in that order; the rest keep their order."""
    def rank(item: pytest.Item) -> int:
        name = item.path.stem
        return LONG_MODULES.index(name) if name in LONG_MODULES else len(LONG_MODULES)
    items.sort(key=rank)


def build_tiny_chain(workdir: Path) -> Path:
    """Run the 4-height chain (TARGET) on the tiny config in `workdir`, one thread a job."""
    workdir.mkdir(parents=True, exist_ok=True)
    write_config(workdir)
    snakemake(workdir, TARGET)
    return workdir


@pytest.fixture(scope="session")
def tiny_chain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A workdir where the 4-height chain (results/synth/eval_N4.csv) ran once on the tiny config, one thread a
    job; shared by the workflow tests and the paper target, so copy it (workflow_helpers.copy_run) to change it.
    Under pytest-xdist the first worker to need it builds it in the run's shared temporary folder; the others
    wait on a file lock and reuse it."""
    if "PYTEST_XDIST_WORKER" not in os.environ:
        return build_tiny_chain(tmp_path_factory.mktemp("chain"))
    shared = tmp_path_factory.getbasetemp().parent  # this run's folder, above each worker's own
    done = shared / "tiny_chain.done"
    with FileLock(shared / "tiny_chain.lock"):
        if not done.exists():
            build_tiny_chain(shared / "tiny_chain")
            done.touch()
    return shared / "tiny_chain"


FAULT_COUNTS = pytest.StashKey[dict[str, int]]()


def fault_counts() -> dict[str, int] | None:
    """This process's fault-campaign counts (tests/test_faults.py), when that module ran here."""
    return getattr(sys.modules.get("test_faults"), "COUNTS", None)


def pytest_sessionfinish(session: pytest.Session) -> None:
    """On a pytest-xdist worker, hand the fault campaign's counts to the controller (workeroutput)."""
    counts = fault_counts()
    if counts and hasattr(session.config, "workeroutput"):
        session.config.workeroutput["fault_campaign"] = dict(counts)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error) -> None:
    """On the pytest-xdist controller: add up the counts each worker handed over."""
    counts = getattr(node, "workeroutput", {}).get("fault_campaign")
    if counts:
        total = node.config.stash.setdefault(FAULT_COUNTS, {})
        for key, value in counts.items():
            total[key] = total.get(key, 0) + value


def pytest_terminal_summary(terminalreporter) -> None:
    """The fault campaign's counts (tests/test_faults.py), when it ran (here or on the xdist workers)."""
    counts = terminalreporter.config.stash.get(FAULT_COUNTS, None) or fault_counts()
    if counts and any(counts.values()):
        terminalreporter.write_sep("-", "fault campaign (issue #6)")
        for key, value in counts.items():
            terminalreporter.write_line(f"{key:<26} {value}")
