"""The Snakemake workflow on the tiny test config: a full chain, partial reruns, kill-and-resume, clear errors."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from workflow_helpers import REPO, TARGET, base_config, copy_run, snakemake, snakemake_command, write_config

pytestmark = pytest.mark.slow


def planned_jobs(workdir: Path, *targets: str) -> dict[str, int]:
    """The jobs a dry run would execute: rule name -> count (from its 'Job stats' table); {} only where the dry
    run says there is nothing to be done (a table this cannot read is an error, not an empty plan)."""
    out = snakemake(workdir, "-n", *targets).stdout
    jobs, in_table = {}, False
    for line in out.splitlines():
        words = line.split()
        if words[:2] == ["job", "count"]:
            in_table = True
        elif in_table and words and words[0] == "total":
            break
        elif in_table and len(words) == 2 and words[1].isdigit():
            jobs[words[0]] = int(words[1])
    assert jobs or "Nothing to be done" in out, out[-3000:]
    return jobs


@pytest.fixture
def finished_run(tiny_chain: Path) -> Path:
    """A workdir where the whole 4-height chain has run once (conftest's, shared: copy it to change it)."""
    return tiny_chain


def test_chain_runs_from_nothing_and_records_provenance(finished_run: Path, tmp_path: Path) -> None:
    lines = (finished_run / TARGET).read_text().splitlines()
    assert lines[0].startswith("# g2a provenance:")
    record = json.loads(lines[0].split(":", 1)[1])
    assert record["g2a_kind"] == "eval" and record["g2a_version"] and record["code_sha256"]
    assert "results/synth/ours/N4.pt" in json.loads(record["inputs_json"])  # the checkpoint it scores
    assert json.loads(record["config_json"]) and record["config_sha256"]
    sequences = [line.split(",")[1] for line in lines[2:]]
    assert sequences == ["uav02", "uav03", "uav04", "uav_test2"]
    for i in range(1, 5):
        assert (finished_run / f"results/synth/ours/N{i}.pt").is_file()
        assert (finished_run / f"results/synth/benchmarks/ours/train_{i}.tsv").is_file()
    assert not list((finished_run / "results/synth/.state").rglob("*.state")), "states are removed when done"
    # a dry run writes Snakemake's log and the effective config: on a copy, as other workers may be copying it
    assert planned_jobs(copy_run(finished_run, tmp_path), TARGET) == {}, "a finished chain plans nothing"
    frozen = finished_run / "results/.config"  # the effective config and the snapshot the jobs read
    assert sorted(p.read_text() for p in frozen.glob("*.yaml")) == [(frozen / "effective.yaml").read_text()] * 2


def test_every_frame_list_is_read_before_the_first_training(finished_run: Path, tmp_path: Path) -> None:
    """A corrupt image in the last height's list is found before N_1 trains (prepare's priority), not hours
    after: one job at a time, N_1 and that list's store both to be made; the profile keeps going with N_1."""
    workdir = copy_run(finished_run, tmp_path)
    for made in ("ours/N1.pt", "frames/uav04.h5"):  # N_1's eval (not made before) reads uav04's store
        (workdir / "results/synth" / made).unlink()
    image = sorted((workdir / "data/synth/uav04/images").glob("*.png"))[-1]
    image.write_bytes(b"not a png")
    result = snakemake(workdir, "results/synth/eval_N1.csv", "--cores", "1", check=False)
    assert result.returncode != 0
    assert image.name in (workdir / "results/synth/logs/prepare_uav04.log").read_text()
    text = result.stdout + result.stderr
    assert text.index("Error in rule prepare") < text.index("rule train_1:"), text[-4000:]


def test_changing_stage_k_reruns_exactly_its_descendants(finished_run: Path, tmp_path: Path) -> None:
    workdir = copy_run(finished_run, tmp_path)
    write_config(workdir, stages={"3": {"iterations": 5}})
    assert planned_jobs(workdir, TARGET) == {"train_3": 1, "pseudolabel_4": 1, "train_4": 1, "eval_4": 1}

    stores = sorted((workdir / "results/synth/frames").glob("*.h5"))
    assert len(stores) == 5  # car00, uav02..uav04 and the test sequence: none may be remade
    untouched = [*stores,
                 *(workdir / f"results/synth/ours/N{i}.pt" for i in (1, 2)),
                 *(workdir / f"results/synth/ours/shards/{name}.h5" for name in ("X2_by_N1", "X2_by_N2", "X3_by_N2"))]
    before = {path: (path.read_bytes(), path.stat().st_mtime_ns) for path in untouched}
    old_n3 = (workdir / "results/synth/ours/N3.pt").read_bytes()
    snakemake(workdir, TARGET)
    for path, (content, mtime) in before.items():
        assert path.read_bytes() == content and path.stat().st_mtime_ns == mtime, path
    assert (workdir / "results/synth/ours/N3.pt").read_bytes() != old_n3


def test_a_setting_that_decides_no_weights_reruns_nothing(finished_run: Path, tmp_path: Path) -> None:
    """checkpoint_every (a resumed stage equals an uninterrupted one) reaches the jobs but retrains nothing."""
    workdir = copy_run(finished_run, tmp_path)
    write_config(workdir, train={"checkpoint_every": 3})
    assert planned_jobs(workdir, TARGET) == {}
    forced = snakemake(workdir, "-n", "-p", "-R", "train_2", "--until", "train_2")  # what the job would be given
    assert '"checkpoint_every": 3' in forced.stdout.split("train --config", 1)[1]
    write_config(workdir, train={"lr": 0.02})  # one that does: every training job
    assert {f"train_{i}" for i in (1, 2, 3, 4)} <= set(planned_jobs(workdir, TARGET))


def test_labelling_and_evaluation_options_rerun_what_reads_them(finished_run: Path, tmp_path: Path) -> None:
    """A pseudo-labelling option relabels every flight height and retrains what trains on the labels (N_1 is
    kept: it reads none); an eval option rescores without training or labelling anything."""
    workdir = copy_run(finished_run, tmp_path)
    write_config(workdir, pseudolabel={"hflip": True})
    assert planned_jobs(workdir, TARGET) == {"pseudolabel_2": 1, "pseudolabel_3": 1, "pseudolabel_4": 1,
                                             "train_2": 1, "train_3": 1, "train_4": 1, "eval_4": 1}
    write_config(workdir, eval={"batch_size": 3})  # the labelling options as the run had them
    assert planned_jobs(workdir, TARGET) == {"eval_4": 1}


def test_a_job_reads_its_runs_config_whatever_the_effective_file_holds_by_then(finished_run: Path,
                                                                               tmp_path: Path) -> None:
    """Another invocation in the folder may rewrite results/.config/effective.yaml while a run's jobs go on (a
    dry run with other settings does): each job reads its own run's snapshot. Here every `g2a` call of the
    jobs first overwrites the effective file with something that is not a config at all."""
    workdir = copy_run(finished_run, tmp_path)
    bin_dir, seen = tmp_path / "bin", tmp_path / "seen.txt"
    bin_dir.mkdir()
    (bin_dir / "g2a").write_text(
        "#!/bin/sh\n"
        f'echo "$G2A_EFFECTIVE_CONFIG $G2A_CONFIG_SNAPSHOT" >> {seen}\n'
        'echo "not: [a config" > "$G2A_EFFECTIVE_CONFIG"\n'
        f'exec {Path(sys.executable).parent / "g2a"} "$@"\n')
    (bin_dir / "g2a").chmod(0o755)
    env = {**os.environ, "PATH": os.pathsep.join([str(bin_dir), str(Path(sys.executable).parent), os.environ["PATH"]])}
    done = subprocess.run(snakemake_command(workdir, TARGET, "-R", "eval_4"), cwd=workdir, env=env,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    frozen = workdir / "results/.config"
    snapshot = next(p for p in frozen.glob("*.yaml") if p.name != "effective.yaml")
    assert seen.read_text().split() == ["results/.config/effective.yaml", f"results/.config/{snapshot.name}"]
    assert (frozen / "effective.yaml").read_text().startswith("not:")  # what the job's g2a did not read


def test_swapped_hyperparameters_are_noticed(finished_run: Path, tmp_path: Path) -> None:
    workdir = copy_run(finished_run, tmp_path)
    config = yaml.safe_load((workdir / "test.yaml").read_text())
    train = config["train"]
    assert (train["iterations"], train["batch_unlabelled"]) == (4, 2)
    train["iterations"], train["batch_unlabelled"] = 2, 4  # the same two values, swapped between two keys
    (workdir / "test.yaml").write_text(yaml.safe_dump(config))
    planned = set(planned_jobs(workdir, TARGET))
    assert planned >= {"train_2", "train_3", "train_4"}
    # N_1 trains stages."1".iterations on labelled frames alone (no unlabelled batch): nothing of N_1's changed
    assert "train_1" not in planned


def test_killed_training_resumes_from_its_saved_state(finished_run: Path, tmp_path: Path) -> None:
    workdir = copy_run(finished_run, tmp_path)
    write_config(workdir, stages={"2": {"iterations": 60, "checkpoint_every": 5}})
    state = workdir / "results/synth/.state/ours/N2.state"
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--profile",
               str(REPO / "profiles" / "default"), "results/synth/ours/N2.pt", "--configfile",
               str(workdir / "test.yaml")]
    process = subprocess.Popen(command, cwd=workdir, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 300
    while not state.is_file() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    time.sleep(0.3)
    os.killpg(process.pid, signal.SIGKILL)  # the whole workflow, training job included
    process.wait()
    assert state.is_file(), "the stage saved a resumable state before it was killed"
    assert not (workdir / "results/synth/ours/N2.pt").exists()

    snakemake(workdir, "--unlock")
    snakemake(workdir, "results/synth/ours/N2.pt")  # the default profile sets --rerun-incomplete
    log = (workdir / "results/synth/logs/ours/train_2.log").read_text()
    assert "resuming N2.pt from iteration" in log
    resumed = (workdir / "results/synth/ours/N2.pt").read_bytes()
    assert not state.exists()

    snakemake(workdir, "-R", "train_2", "--until", "train_2")  # the same stage, uninterrupted
    assert "resuming" not in (workdir / "results/synth/logs/ours/train_2.log").read_text()
    assert (workdir / "results/synth/ours/N2.pt").read_bytes() == resumed


def test_missing_real_dataset_fails_at_once_with_where_to_put_it(tmp_path: Path) -> None:
    write_config(tmp_path)
    result = snakemake(tmp_path, "-n", "results/airsim/eval_N10.csv", check=False)
    text = result.stdout + result.stderr
    assert result.returncode != 0
    assert "data/airsim not found" in text and "results/synth/eval_N10.csv" in text


def test_invalid_config_is_rejected_by_the_schema(tmp_path: Path) -> None:
    write_config(tmp_path, train={"lr": -0.5})
    result = snakemake(tmp_path, "-n", TARGET, check=False)
    assert result.returncode != 0
    assert "On instance['train']['lr']:\n    -0.5" in result.stdout + result.stderr  # the key and its value


def test_results_elsewhere_is_refused_with_the_way_to_move_them(tmp_path: Path) -> None:
    write_config(tmp_path, results="out")
    result = snakemake(tmp_path, "-n", TARGET, check=False)
    assert result.returncode != 0
    assert "--directory" in result.stdout + result.stderr and not (tmp_path / "out").exists()


def test_height_beyond_the_dataset_is_a_clear_error(tmp_path: Path) -> None:
    write_config(tmp_path)
    result = snakemake(tmp_path, "-n", "results/synth/eval_N7.csv", check=False)
    assert result.returncode != 0
    assert "so there is no stage N7" in result.stdout + result.stderr


@pytest.mark.parametrize(("target", "message", "fix"), [
    ("results/synth/eval_N99.csv", "so there is no stage N99", "eval_N1.csv … eval_N4.csv"),
    ("results/synth/seeds/1/eval_N0.csv", "so there is no stage N0", "eval_N1.csv … eval_N4.csv"),
    ("results/synth/eval_N03.csv", "eval_N03.csv names no stage", "Fix: ask for eval_N3.csv"),
])
def test_a_stage_no_rule_has_is_a_clear_error(tmp_path: Path, target: str, message: str, fix: str) -> None:
    write_config(tmp_path)  # N99: beyond every data set's heights, so no stage rule has it; N0, N03: never rules
    result = snakemake(tmp_path, "-n", target, check=False)
    text = result.stdout + result.stderr
    assert result.returncode != 0
    assert message in text and fix in text, text[-3000:]
    assert "MissingRuleException" not in text


def test_slurm_profile_passes_a_dry_run(tmp_path: Path) -> None:
    write_config(tmp_path)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "-n", "--profile",
               str(REPO / "profiles" / "slurm"), TARGET, "--configfile", str(tmp_path / "test.yaml")]
    result = subprocess.run(command, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "train_4" in result.stdout


def test_lint_is_clean(tmp_path: Path) -> None:
    write_config(tmp_path)
    result = snakemake(tmp_path, "--lint", check=False)
    assert result.returncode == 0 and "Congratulations" in result.stdout + result.stderr, result.stdout[-3000:]


def test_processes_launch_a_training_job_under_torchrun(tmp_path: Path) -> None:
    stages = yaml.safe_load((REPO / "config" / "test.yaml").read_text()).get("stages", {})
    write_config(tmp_path, stages={**stages, "2": {**stages.get("2", {}), "processes": 2}})
    commands = [line for line in snakemake(tmp_path, "-n", "-p", "results/synth/ours/N2.pt").stdout.splitlines()
                if " train --config " in line]
    assert len(commands) == 2, commands
    assert "Shell command: g2a train " in commands[0] and "--stage N1" in commands[0]
    assert "torchrun --standalone --nproc_per_node=2 -m g2a.cli train " in commands[1]
    assert "--stage N2" in commands[1] and '"processes": 2' in commands[1]


def test_jobs_find_g2a_without_an_activated_environment(tmp_path: Path) -> None:
    """`.venv/bin/snakemake …` as the README writes it, with .venv/bin not on PATH: the jobs' `g2a` is found
    (the Snakefile's shell prefix appends the bin folder of the Python running Snakemake)."""
    write_config(tmp_path)
    bare = {key: value for key, value in os.environ.items() if key != "PATH"} | {"PATH": "/usr/bin:/bin"}
    assert subprocess.run(["sh", "-c", "command -v g2a"], env=bare, capture_output=True).returncode != 0
    result = subprocess.run(snakemake_command(tmp_path, "data/synth/synth.json"), cwd=tmp_path, env=bare,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert (tmp_path / "data/synth/synth.json").is_file()


def test_the_synth_rule_reruns_over_its_own_data_and_keeps_a_users(tmp_path: Path) -> None:
    """Snakemake deletes the synth rule's output (synth.json) before rerunning it; the tree g2a synth made is
    still replaced (its marker); a data set of the user's own under the synthetic root is moved aside, kept."""
    write_config(tmp_path)
    snakemake(tmp_path, "data/synth/synth.json")
    first = json.loads((tmp_path / "data/synth/synth.json").read_text())["options"]["seed"]
    config = base_config()
    config["datasets"]["synth"]["synth"]["seed"] = first + 1
    write_config(tmp_path, config)
    snakemake(tmp_path, "data/synth/synth.json")  # a changed param: reruns
    assert json.loads((tmp_path / "data/synth/synth.json").read_text())["options"]["seed"] == first + 1
    for entry in (tmp_path / "data/synth").iterdir():
        shutil.rmtree(entry) if entry.is_dir() else entry.unlink()
    (tmp_path / "data/synth/car00").mkdir()
    (tmp_path / "data/synth/car00/frame.png").write_bytes(b"the user's")
    config["datasets"]["synth"]["synth"]["seed"] = first + 2
    write_config(tmp_path, config)
    snakemake(tmp_path, "data/synth/synth.json")
    kept = list((tmp_path / "data").glob("synth.kept-*"))
    assert len(kept) == 1 and (kept[0] / "car00/frame.png").read_bytes() == b"the user's"
    assert f"moved to {kept[0].relative_to(tmp_path)}" in (tmp_path / "results/synth/logs/synth.log").read_text()
