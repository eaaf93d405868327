"""profiles/slurm: its per-rule resources (dry run), and the tiny chain on a one-node Slurm (tests/slurm/run.sh)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "tests" / "slurm" / "run.sh"
SKIP_CODE = 77
TIMEOUT_S = 1800


def environment() -> dict[str, str]:
    """This interpreter's bin first on PATH, so the script and the Slurm jobs find snakemake and g2a."""
    return {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}


def planned_resources(out: str) -> dict[str, tuple[int, dict[str, str]]]:
    """rule name -> (threads, resources) of each job a dry run printed (threads 1 is not printed)."""
    jobs = {}
    for block in re.split(r"\n\s*\n", out):
        rule = re.search(r"^(?:local)?rule (\w+):", block, re.M)
        if not rule:
            continue
        threads = re.search(r"^\s+threads: (\d+)$", block, re.M)
        resources = re.search(r"^\s+resources: (.*)$", block, re.M)
        pairs = dict(item.split("=", 1) for item in resources.group(1).split(", ")) if resources else {}
        jobs[rule.group(1)] = (int(threads.group(1)) if threads else 1, pairs)
    return jobs


def dry_run_jobs(tmp_path: Path, profile: Path) -> dict[str, tuple[int, dict[str, str]]]:
    """Each planned rule's threads and resources under `profile`, for config/test.yaml with 12 heights."""
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    config["datasets"]["synth"]["heights"] += [{"height": h, "sequence": f"uav{h:02d}"} for h in range(5, 13)]
    (tmp_path / "test.yaml").write_text(yaml.safe_dump(config))
    targets = ["results/synth/eval_N12.csv", "results/synth/eval_oracle.csv", "results/synth/eval_pseudo_labeling.csv"]
    # --cores 64: a dry run otherwise assumes 1 core and caps every job's threads at 1
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-n", "--cores", "64",
               "--workflow-profile", "none", "--profile", str(profile), *targets,
               "--configfile", str(tmp_path / "test.yaml")]
    result = subprocess.run(command, cwd=tmp_path, env=environment(), capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return planned_resources(result.stdout)


@pytest.mark.slow
def test_slurm_profile_gives_train_a_gpu_and_pseudolabel_eval_cpus(tmp_path: Path) -> None:
    """Every stage's rule gets its kind's resources, also past the 10 heights of the shipped configs."""
    jobs = dry_run_jobs(tmp_path, REPO / "profiles" / "slurm")
    stages = {f"{kind}_{i}" for i in range(2, 13) for kind in ("train", "pseudolabel")} | {"train_1", "eval_12"}
    others = {"train_baseline", "pseudolabel_by_ground_only", "eval_baseline", "synth"}
    assert stages | others <= set(jobs), sorted(jobs)
    for rule, (threads, resources) in jobs.items():
        assert resources.get("slurm_partition") == "debug", rule
        if rule.startswith("train_"):
            assert threads == 8 and resources["gpu"] == "1" and int(resources["mem_mb"]) == 16000, rule
            assert int(resources["runtime"]) == (240 if rule == "train_baseline" else 120), rule
        elif rule.startswith(("pseudolabel_", "eval_")):
            assert threads == 4 and "gpu" not in resources and int(resources["mem_mb"]) == 4000, rule
        else:
            assert "gpu" not in resources, rule


@pytest.mark.slow
def test_a_stage_rule_named_in_the_profile_keeps_its_patterns_other_resources(tmp_path: Path) -> None:
    profile = yaml.safe_load((REPO / "profiles" / "slurm" / "config.yaml").read_text())
    profile["set-resources"]["train_2"] = {"runtime": 300}
    profile["set-threads"]["train_3"] = 6
    (tmp_path / "profile").mkdir()
    (tmp_path / "profile" / "config.yaml").write_text(yaml.safe_dump(profile))
    jobs = dry_run_jobs(tmp_path, tmp_path / "profile")
    threads, resources = jobs["train_2"]
    assert (threads, resources["gpu"], int(resources["mem_mb"]), int(resources["runtime"])) == (8, "1", 16000, 300)
    threads, resources = jobs["train_3"]
    assert (threads, resources["gpu"], int(resources["runtime"])) == (6, "1", 120)


@pytest.mark.slurm
@pytest.mark.slow
def test_tiny_chain_through_a_local_slurm_equals_a_local_run() -> None:
    """tests/slurm/run.sh: a one-node Slurm on localhost runs the chain; outputs equal a local run's."""
    process = subprocess.Popen(["bash", str(SCRIPT)], cwd=REPO, env=environment(), stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        output, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        process.send_signal(signal.SIGTERM)  # its trap cancels the jobs and stops the daemons it started
        try:
            output, _ = process.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            os.killpg(process.pid, signal.SIGKILL)
            output, _ = process.communicate()
        pytest.fail(f"{SCRIPT.relative_to(REPO)} ran past {TIMEOUT_S}s; its output ends:\n{output[-6000:]}")
    if process.returncode == SKIP_CODE:
        reasons = [line for line in output.splitlines() if line.startswith("SKIP:")]
        pytest.skip(reasons[-1] if reasons else f"{SCRIPT.relative_to(REPO)} exited {SKIP_CODE} (skipped)")
    print(output[-3000:])  # progress lines and wall times, shown by pytest -rP
    lines = output.splitlines()
    assert process.returncode == 0 and "PASS" in lines and "FAIL" not in lines, (
        f"{SCRIPT.relative_to(REPO)} exited {process.returncode}; its output ends:\n{output[-6000:]}")
