"""The benchmark scripts' own logic (their figures come from runs, not from tests)."""

from __future__ import annotations

import importlib.util
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"


def load(name: str):
    """A benchmarks/<name>.py script as a module."""
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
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
    one_go = timed_run.Segment(start, 4530.0, 49, "done", "AMD EPYC", "a command")  # a run in one go
    header, _, row = timed_run.wall_table(["results/synth/paper/main_table.csv"],
                                          ["--configfile", "config/one_seed.yaml"], [one_go])
    assert header.split(" | ")[-1] == "wall min |"
    cells = [c.strip() for c in row.strip("|").split("|")]
    assert cells == ["`snakemake --profile profiles/default results/synth/paper/main_table.csv --configfile "
                     "config/one_seed.yaml`", "49", "AMD EPYC", "2026-12-17 06:00", "2026-12-17 07:15", "75.5"]


def test_timed_run_sums_the_segments_of_a_killed_and_resumed_run(tmp_path: Path) -> None:
    """--segments: a segment left `running` was killed (its time as of its last heartbeat); the run's wall time
    is the sum of its segments, on the CPUs they ran on; the end is written while it runs; an interrupted
    segment is killed; a finished run's file, and another command's, are not reused."""
    timed_run = load("timed_run")
    segments = tmp_path / "wall.tsv"
    command = "snakemake --profile profiles/default results/synth/paper/index.md (in /work/run)"
    start = datetime(2026, 12, 18, 16, 8, 3, tzinfo=UTC)
    timed_run.write_segments(segments, [timed_run.Segment(start, 9000.0, 256, "running", "Intel Xeon", command)])
    seen = []

    def run() -> int:  # the heartbeat rewrites the file while snakemake runs
        time.sleep(0.3)
        seen.append(timed_run.read_segments(segments))
        return 1

    code, done = timed_run.timed_segment(segments, 220, command, "AMD EPYC", run, heartbeat_s=0.05)
    assert code == 1 and [s.outcome for s in done] == ["killed", "failed"]
    assert seen[0][-1].outcome == "running" and seen[0][-1].seconds > 0

    def interrupted() -> int:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        timed_run.timed_segment(segments, 40, command, "AMD EPYC", interrupted, heartbeat_s=0.05)
    code, done = timed_run.timed_segment(segments, 30, command, "AMD EPYC", lambda: 0, heartbeat_s=0.05)
    assert code == 0 and [s.outcome for s in timed_run.read_segments(segments)] == ["killed", "failed", "killed",
                                                                                    "done"]
    assert [s.jobs for s in done] == [256, 220, 40, 30] and done[0].end == datetime(2026, 12, 18, 18, 38, 3,
                                                                                    tzinfo=UTC)
    lines = timed_run.wall_table(["results/synth/paper/index.md"], [], done)
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert cells[1:3] == ["256", "Intel Xeon + AMD EPYC"] and cells[-1] == "150.0"  # jobs at its start; 150 min
    assert lines[-1].startswith("In 4 segments (3 killed or failed and resumed): wall min is their sum")
    with pytest.raises(SystemExit, match="ended with every job done"):
        timed_run.timed_segment(segments, 0, command, "AMD EPYC", lambda: 0)
    segments.unlink()
    timed_run.timed_segment(segments, 5, command, "AMD EPYC", lambda: 1)
    with pytest.raises(SystemExit, match="segments of another run"):
        timed_run.timed_segment(segments, 5, command.replace("index.md", "main_table.csv"), "AMD EPYC", lambda: 0)


def test_job_times_reads_benchmarks_below_another_root(tmp_path: Path) -> None:
    """A target's job times from an archive's results/ (`--results-in`), a job never run counted as missing."""
    job_times = load("job_times")
    planned = [Path("results/synth/benchmarks/seeds/1/train_1.tsv"),
               Path("results/synth/benchmarks/seeds/1/train_2.tsv"),
               Path("results/synth/benchmarks/seeds/1/eval_10.tsv")]
    for name, seconds in (("train_1.tsv", 600.0), ("eval_10.tsv", 30.0)):
        kept = tmp_path / "results/synth/benchmarks/seeds/1" / name
        kept.parent.mkdir(parents=True, exist_ok=True)
        kept.write_text(f"s\th:m:s\n{seconds}\t0:10:00\n")
    lines = job_times.time_table(planned, tmp_path)
    assert lines[2] == "| seeds/1 | 3 | 1 | 10.0 | 0.0 | 0.5 | 0.0 | 10.5 |"
    assert lines[-1] == "3 jobs, 1 not run yet; measured jobs add up to 0.17 h (630 s)"


JOB_BLOCKS = """
[Fri Dec 18 18:52:32 2026]
rule train_2:
    input: results/synth/frames/car00.h5, results/synth/ours/N1.pt
    output: results/synth/ours/N2.pt, results/synth/ours/N2.curve.csv
    log: results/synth/logs/ours/train_2.log
    benchmark: results/synth/benchmarks/ours/train_2.tsv
    reason: Forced execution
Shell command: g2a train --out results/synth/ours/N2.pt > results/synth/logs/ours/train_2.log 2>&1

[Fri Dec 18 18:52:32 2026]
rule eval_2:
    output: results/synth/eval_N2.csv
    benchmark: results/synth/benchmarks/eval_2.tsv

[Fri Dec 18 18:52:32 2026]
localrule all:
    input: results/synth/eval_N2.csv
"""


def test_job_times_adds_a_resumed_jobs_earlier_attempts_from_its_curve(tmp_path: Path) -> None:
    """A job killed and resumed: its benchmark holds the last attempt, its curve's earlier_attempts_seconds the
    time before (the state it resumed from), in the table and in the estimate of the same job of another seed;
    a curve of one attempt, or of before the column, adds nothing."""
    job_times = load("job_times")
    jobs = job_times.jobs_in_dry_run(JOB_BLOCKS)
    assert jobs == {Path("results/synth/benchmarks/eval_2.tsv"): None,
                    Path("results/synth/benchmarks/ours/train_2.tsv"): Path("results/synth/ours/N2.curve.csv")}
    for name, seconds in (("ours/train_2.tsv", 100.0), ("eval_2.tsv", 30.0)):
        (tmp_path / "results/synth/benchmarks" / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / "results/synth/benchmarks" / name).write_text(f"s\th:m:s\n{seconds}\t0:01:00\n")
    curve = tmp_path / "results/synth/ours/N2.curve.csv"
    curve.parent.mkdir(parents=True)
    curve.write_text("iteration,loss,seconds,attempt,earlier_attempts_seconds\n10,0.9,84.0,2,80.0\n")
    lines = job_times.time_table(list(jobs), tmp_path, curves=jobs)
    assert lines[2] == "| train.seed (chain, baselines, data) | 2 | 0 | 3.0 | 0.0 | 0.5 | 0.0 | 3.5 |"  # 100 + 80 s
    assert lines[-1] == ("2 jobs, 0 not run yet; measured jobs add up to 0.06 h (210 s), 80 s of it earlier "
                         "attempts of 1 resumed jobs")
    other_seed = Path("results/synth/benchmarks/seeds/1/ours/train_2.tsv")
    estimated = job_times.time_table([*jobs, other_seed], tmp_path, estimate=True, curves=jobs)
    assert estimated[2] == "| seeds/1 | 1 | 1 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 3.0 |"  # as seed 0's, 180 s
    curve.write_text("iteration,loss,seconds,attempt,earlier_attempts_seconds\n10,0.9,4.0,1,0.0\n")
    assert job_times.time_table(list(jobs), tmp_path, curves=jobs)[-1].endswith("(130 s)")
    curve.write_text("iteration,loss,images_per_s\n10,0.9,30.0\n")  # a curve of before the columns
    assert job_times.time_table(list(jobs), tmp_path, curves=jobs)[-1].endswith("(130 s)")
    with pytest.raises(SystemExit, match="names 2 benchmark files"):
        job_times.jobs_in_dry_run(JOB_BLOCKS.replace("    reason: Forced", "    benchmark: b.tsv\n    reason: Forced"))


def test_job_times_estimates_a_missing_job_from_the_same_job_measured_elsewhere(tmp_path: Path) -> None:
    """--estimate: seed 2's train_2 from the same job of the other seeds (not from the ablations' train_2), an
    ablation's from its own other seed, a baseline from another baseline; a job with nothing like it measured
    is counted and left out."""
    job_times = load("job_times")
    bench = tmp_path / "results/synth/benchmarks"
    for path, seconds in (("seeds/1/train_2.tsv", 100.0), ("ablations/a/train_2.tsv", 200.0),
                          ("ablations/b/train_2.tsv", 400.0), ("ours/train_2.tsv", 60.0),
                          ("baselines/train_classmix.tsv", 300.0)):
        (bench / path).parent.mkdir(parents=True, exist_ok=True)
        (bench / path).write_text(f"s\th:m:s\n{seconds}\t0:01:00\n")
    planned = [Path("results/synth/benchmarks") / p for p in (
        "ours/train_2.tsv", "seeds/2/train_2.tsv", "seeds/2/baselines/train_oracle.tsv", "seeds/2/synth.tsv",
        "ablations/b/seeds/2/train_2.tsv", "ablations/c/seeds/2/train_2.tsv")]
    lines = job_times.time_table(planned, tmp_path, estimate=True)
    assert lines[0].endswith("| total min | missing, estimated min |")
    # seed 2: train_2 as the method's other seeds' (the train seed's ours/train_2 and seed 1's: median of 60 and
    # 100 s, 80 s), the Oracle as ClassMix (300 s),
    # synth unknown; ablation b's as its seed 0 (400 s); c, never measured, as any train_2 (median of all: 150 s)
    assert lines[2] == "| ablations/b | 1 | 1 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 6.7 |"
    assert lines[3] == "| ablations/c | 1 | 1 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 2.5 |"
    assert lines[4] == "| seeds/2 | 3 | 3 | 0.0 | 0.0 | 0.0 | 0.0 | 0.0 | 6.3 |"
    assert lines[-1] == ("6 jobs, 5 not run yet; measured jobs add up to 0.02 h (60 s); the jobs not run yet, "
                         "estimated from the same jobs measured here, 0.26 h (930 s), in all 0.28 h "
                         "(left out, with nothing like them measured: 1 jobs)")
    assert job_times.time_table(planned, tmp_path)[0].endswith("| total min |")  # without it, as before
    assert {job_times.job_key(bench / p) for p in ("ours/train_2.tsv", "seeds/1/train_2.tsv")} == {"ours/train_2"}
    assert job_times.job_key(bench / "ablations/b/seeds/2/train_2.tsv") == "ablations/b/train_2"


def test_stage_losses_mean_of_a_curve_column(tmp_path: Path) -> None:
    stage_losses = load("stage_losses")
    curve = tmp_path / "N2.curve.csv"
    curve.write_text("# g2a provenance: {}\niteration,loss,loss_supervised\n10,0.5,0.2\n20,0.9,0.4\n30,0.4,0.3\n")
    assert stage_losses.largest_loss(curve) == (0.9, 20)
    assert abs(stage_losses.mean_of(curve, "loss_supervised") - 0.3) < 1e-12
    assert set(stage_losses.stage_curves(tmp_path)) == {2}


def test_labelling_views_parse_and_tabulate() -> None:
    views = load("labelling_views")
    assert views.parse_view("1") == ((1.0,), False)
    assert views.parse_view("1,1.25+flip") == ((1.0, 1.25), True)
    with pytest.raises(ValueError, match="S\\[,S...\\]\\[\\+flip\\]"):
        views.parse_view("1.5+mirror")
    text = views.markdown([("N1.pt", "uav03.h5", "1+flip", 0.51234, np.array([0.5, 0.25]))], ["Road", "Car"])
    assert text.splitlines()[0] == "| checkpoint | frames | view | mIoU | Road | Car |"
    assert text.splitlines()[2] == "| `N1.pt` | `uav03.h5` | `1+flip` | 0.512 | 0.50 | 0.25 |"


def test_same_results_names_the_first_cell_that_moved(tmp_path: Path) -> None:
    """benchmarks/same_results.py: provenance lines aside, equal rows are `same`; one changed score is named."""
    same_results = load("same_results")
    header = "model,sequence,height,miou\n"
    for run, miou, version in (("old", "0.512345", "a"), ("new", "0.512346", "b")):
        folder = tmp_path / run / "results/synth"
        folder.mkdir(parents=True)
        (folder / "eval_N1.csv").write_text(f'# g2a provenance: {{"g2a_version": "{version}"}}\n{header}'
                                            "N1,uav02,2.0,0.400000\n")
        (folder / "eval_N4.csv").write_text(f"{header}N4,uav02,2.0,0.500000\nN4,uav03,3.0,{miou}\n")
    verdicts = same_results.compare(tmp_path / "old", tmp_path / "new",
                                    ["results/synth/eval_N1.csv", "results/synth/eval_N4.csv"])
    assert verdicts[0] == ("results/synth/eval_N1.csv", "same", "1 rows, every cell")
    assert verdicts[1] == ("results/synth/eval_N4.csv", "DIFFERS", "row 1 (uav03), miou: 0.512345 against 0.512346")


def test_view_distance_compares_the_default_cull_with_a_far_one() -> None:
    view = load("view_distance")
    (same,) = view.compare(0, (24, 40), [1.0], [0], far=view.VIEW_DISTANCE)  # the same distance: no change
    assert same["labels_changed"] == same["sky_in_place_of_objects"] == same["mean_abs_rgb"] == 0.0
    (far,) = view.compare(0, (24, 40), [1.0], [0], far=600.0)
    assert 0 < far["sky_in_place_of_objects"] <= far["labels_changed"] < 0.05
    text = view.markdown([far], 600.0)
    assert text.splitlines()[0].endswith("| s/frame at 90 m | s/frame at 600 m |")
    assert text.splitlines()[2].startswith(f"| 1 m | {100 * far['labels_changed']:.2f} % |")


def test_ground_only_curve_writes_a_config_g2a_accepts(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Its world's config keeps the synthetic data set's one root (data/synth, under the world's folder, where
    the commands run) with the world's seed and frame count: load_config refuses a synth: block elsewhere."""
    from g2a.config import dataset_spec, load_config

    monkeypatch.syspath_prepend(str(BENCHMARKS))  # its `cli_runs` import
    curve = load("ground_only_curve")
    args = curve.argparse.Namespace(config=Path(__file__).resolve().parents[1] / "config" / "config.yaml",
                                    frames=7, threads=1)
    path, entry = curve.world_config(args, tmp_path, seed=3)
    config = load_config(path)
    assert config["datasets"]["synth"]["synth"]["seed"] == 3
    assert config["datasets"]["synth"]["synth"]["frames_per_height"] == 7
    assert dataset_spec(config, "synth").test is None and config["datasets"]["synth"]["root"] == "data/synth"
    assert entry == config["datasets"]["synth"]  # what it returns is what it wrote


def test_own_wall_subtracts_the_union_of_the_pauses_clipped_to_each_segment(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two overlapping pauses count once; a pause across a segment's end counts only inside it; a pause between
    segments not at all. The segments are read as timed_run.py reads them (a damaged file is named)."""
    monkeypatch.syspath_prepend(str(BENCHMARKS))  # its `timed_run` import
    own_wall = load("own_wall")
    segments = tmp_path / "wall.tsv"
    segments.write_text("start\tend\tseconds\tjobs\toutcome\tcpu\tcommand\n"
                        "2026-12-20T10:00:00+00:00\t2026-12-20T11:00:00+00:00\t3600\t9\tkilled\tX\tsnakemake\n"
                        "2026-12-20T12:00:00+00:00\t2026-12-20T12:30:00+00:00\t1800\t5\trunning\tX\tsnakemake\n")
    log = tmp_path / "pauses.log"
    log.write_text("2026-12-20 10:10:00 2026-12-20 10:20:00 600 s paused: pytest\n"
                   "2026-12-20 10:15:00 2026-12-20 10:25:00 600 s paused: ci\n"  # overlaps the first by 5 min
                   "2026-12-20 10:55:00 2026-12-20 11:05:00 600 s paused: ci\n"  # 5 min inside the first segment
                   "2026-12-20 11:30:00 2026-12-20 11:40:00 600 s paused: ci\n\n")  # between the segments
    first, second = own_wall.segments(segments, own_wall.read_pauses(log))
    assert (first.pauses, first.listed, first.union, first.own) == (3, 1500.0, 1200.0, 2400.0)
    assert (second.pauses, second.own) == (0, 1800.0)
    log.write_text("10:10 yesterday\n")
    with pytest.raises(SystemExit, match="line 1 is not"):
        own_wall.read_pauses(log)
    segments.write_text("start\tend\n2026-12-20T10:00:00+00:00\t2026-12-20T11:00:00+00:00\n")
    with pytest.raises(SystemExit, match="wall.tsv: not a segments file of timed_run.py"):
        own_wall.segments(segments, [])
    with pytest.raises(SystemExit, match="absent.tsv: no such segments file"):
        own_wall.segments(tmp_path / "absent.tsv", [])
