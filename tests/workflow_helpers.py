"""Running the repo's Snakefile from tests: in a tmp workdir, on the tiny test config (config/test.yaml).

Import from tests (pytest puts this folder on sys.path): `from workflow_helpers import snakemake, ...`.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[1]
TARGET = "results/synth/eval_N4.csv"


def snakemake_env() -> dict[str, str]:
    """The environment of a workflow run: this interpreter's bin folder first (for `g2a` and `snakemake`)."""
    return {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}


def snakemake_command(workdir: Path, *args: str, profile: str = "default") -> list[str]:
    """The command line of a snakemake run on the repo's Snakefile with `workdir`'s test.yaml."""
    # the tiny jobs run two at a time (one thread each): two model jobs too, not the profile's one
    return [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--profile",
            str(REPO / "profiles" / profile), *args, "--configfile", str(workdir / "test.yaml"),
            "--resources", "model_jobs=2"]


def snakemake(workdir: Path, *args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    """Run snakemake on the repo's Snakefile in `workdir` with its test config (and the default profile)."""
    result = subprocess.run(snakemake_command(workdir, *args), cwd=workdir, env=snakemake_env(),
                            capture_output=True, text=True, timeout=900)
    if check and result.returncode != 0:
        raise AssertionError(f"snakemake failed ({result.returncode}):\n{result.stdout[-4000:]}\n"
                             f"{result.stderr[-4000:]}")
    return result


# A tiny job is ~10 s of imports (one thread) around < 1 s of work: with one thread each, two run at once.
# (tests/slurm/run.sh keeps config/test.yaml's 2 threads: its Slurm run and its local run must agree bitwise.)
ONE_THREAD_A_JOB = dict.fromkeys(("train", "pseudolabel", "eval", "prepare", "synth"), 1)


def base_config(**changes: Any) -> dict[str, Any]:
    """config/test.yaml, one thread a job, with top-level keys replaced by `changes`."""
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    config["threads"] = dict(ONE_THREAD_A_JOB)
    config.update(changes)
    return config


def write_config(workdir: Path, config: dict[str, Any] | None = None, **changes: Any) -> None:
    """Write `workdir`/test.yaml: `config` (default: config/test.yaml) with `changes`; a dict change is merged
    into that section, as Snakemake merges config files (so `stages={"3": …}` keeps the tiny N_1)."""
    config = dict(base_config() if config is None else config)
    for key, value in changes.items():
        config[key] = {**config[key], **value} if isinstance(value, dict) and isinstance(config.get(key), dict) \
            else value
    (workdir / "test.yaml").write_text(yaml.safe_dump(config))


def copy_run(finished: Path, tmp_path: Path) -> Path:
    workdir = tmp_path / "run"
    shutil.copytree(finished, workdir, symlinks=True)  # copy2 keeps mtimes, so nothing looks outdated
    return workdir
