"""`g2a archive`: a run's small results kept in a folder laid out as results/, merged across runs, never changed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from g2a.archive import archive_results
from g2a.cli import main
from g2a.errors import G2AError
from g2a.io import sha256_file
from g2a.models import checkpoint_provenance, save_checkpoint

CLASSES = ["Plant", "Building", "Road", "Sky", "Car", "Ground", "Fence", "Pole", "Others"]


def write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def fake_results(root: Path, seed: int = 0) -> Path:
    """A results/ folder as a run leaves it: scores, job times, tables, a checkpoint, and what is not kept."""
    results = root / "results"
    replica = "" if seed == 0 else f"seeds/{seed}/"
    chain = "ours/" if seed == 0 else replica   # where the checkpoints are, as the workflow lays them out
    synth = results / "synth"
    write(synth / f"{replica}eval_N1.csv", f"# g2a provenance: {{}}\nheight,miou\n2,0.5{seed}\n")
    write(synth / f"ablations/no_nearest_neighbour/{replica}eval_N10.csv", "height,miou\n2,0.4\n")
    write(synth / f"benchmarks/{replica}train_1.tsv", "s\th:m:s\n12.5\t0:00:12\n")
    write(synth / "report/miou_table.md", "| method |\n")
    write(synth / "inspect/summary.json", "{}\n")
    write(synth / "inspect/montage.png", "the montage is not kept\n")
    write(synth / f"logs/{replica}eval_N1.csv", "a log that happens to match a kept name\n")
    write(synth / f"{chain}N1.curve.csv", "iteration,loss\n")
    write(synth / f"{chain}shards/X2_by_N1.h5", "label shards are not kept\n")
    write(results / ".config/effective.yaml", "train: {}\n")
    provenance = checkpoint_provenance(config={"lr": 0.05, "seed": seed}, inputs={"frames": "ab" * 32},
                                       seed=seed, num_classes=9, classes=CLASSES, dataset="synth")
    save_checkpoint(synth / f"{chain}N1.pt", {"w": torch.arange(4.0)}, provenance)
    return results


def listing(folder: Path) -> list[str]:
    return sorted(str(p.relative_to(folder)) for p in folder.glob("**/*") if p.is_file())


def test_archive_keeps_scores_times_tables_and_checkpoint_provenance(tmp_path: Path) -> None:
    results = fake_results(tmp_path / "run")
    summary = archive_results(results, tmp_path / "archive")
    assert listing(tmp_path / "archive") == [
        "results/synth/ablations/no_nearest_neighbour/eval_N10.csv",
        "results/synth/benchmarks/train_1.tsv",
        "results/synth/eval_N1.csv",
        "results/synth/inspect/summary.json",
        "results/synth/ours/N1.curve.csv",
        "results/synth/ours/N1.pt.provenance.json",
        "results/synth/report/miou_table.md",
    ]
    assert len(summary.copied) == 7 and not summary.unchanged
    kept = tmp_path / "archive/results/synth/eval_N1.csv"
    assert kept.read_bytes() == (results / "synth/eval_N1.csv").read_bytes()
    record = json.loads((tmp_path / "archive/results/synth/ours/N1.pt.provenance.json").read_text())
    assert record["file_sha256"] == sha256_file(results / "synth/ours/N1.pt")
    assert record["config"] == {"lr": 0.05, "seed": 0}   # the settings, parsed from the checkpoint's JSON
    assert record["inputs"] == {"frames": "ab" * 32}
    assert record["g2a_version"].startswith("0.")


def test_a_results_folder_below_a_folder_named_logs_is_archived(tmp_path: Path) -> None:
    """Only the jobs' own logs/ folder is left out, not a path that happens to pass through one."""
    results = fake_results(tmp_path / "logs" / "run")
    assert len(archive_results(results, tmp_path / "archive").copied) == 7
    assert "results/synth/logs/eval_N1.csv" not in listing(tmp_path / "archive")


def test_archive_merges_runs_and_skips_what_it_holds(tmp_path: Path) -> None:
    archive = tmp_path / "archive"
    archive_results(fake_results(tmp_path / "seed0"), archive)
    second = archive_results(fake_results(tmp_path / "seed1", seed=1), archive)
    # seed 1's files are new; the files both runs share (same bytes) are skipped
    assert {str(p) for p in second.copied} == {
        "results/synth/seeds/1/eval_N1.csv", "results/synth/ablations/no_nearest_neighbour/seeds/1/eval_N10.csv",
        "results/synth/benchmarks/seeds/1/train_1.tsv", "results/synth/seeds/1/N1.pt.provenance.json",
        "results/synth/seeds/1/N1.curve.csv"}
    assert {str(p) for p in second.unchanged} == {"results/synth/report/miou_table.md",
                                                  "results/synth/inspect/summary.json"}
    again = archive_results(tmp_path / "seed1" / "results", archive)
    assert not again.copied and len(again.unchanged) == 7


def test_archive_refuses_to_change_a_file_and_writes_nothing(tmp_path: Path) -> None:
    archive = tmp_path / "archive"
    archive_results(fake_results(tmp_path / "first"), archive)
    before = {name: (archive / name).read_bytes() for name in listing(archive)}
    other = fake_results(tmp_path / "second")
    write(other / "synth/eval_N1.csv", "height,miou\n2,0.9\n")        # a different run's score, same path
    write(other / "synth/paper/main_table.md", "| new |\n")            # and a file the archive lacks
    with pytest.raises(G2AError, match=r"eval_N1.csv: already archived with other contents") as error:
        archive_results(other, archive)
    assert "another folder" in str(error.value) and "--keep-archived" in str(error.value)
    assert {name: (archive / name).read_bytes() for name in listing(archive)} == before


def test_archive_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    results = fake_results(tmp_path / "run")
    assert main(["archive", "--results", str(results), "--to", str(tmp_path / "kept")]) == 0
    assert json.loads(capsys.readouterr().out)["copied"] == 7
    assert main(["archive", "--results", str(tmp_path / "nothing"), "--to", str(tmp_path / "kept")]) == 2
    assert "nothing: results folder not found" in capsys.readouterr().err


def test_keep_archived_keeps_the_archived_version_and_archives_the_rest(tmp_path: Path) -> None:
    """A job rerun as a dependency of a new run (another timing) keeps its archived version; new files go in."""
    archive = tmp_path / "archive"
    archive_results(fake_results(tmp_path / "first"), archive)
    timing = (archive / "results/synth/benchmarks/train_1.tsv").read_bytes()
    rerun = fake_results(tmp_path / "rerun")
    write(rerun / "synth/benchmarks/train_1.tsv", "s\th:m:s\n13.0\t0:00:13\n")   # N_1 again, another timing
    write(rerun / "synth/ablations/interval_3/eval_N4.csv", "height,miou\n2,0.3\n")  # the new run
    summary = archive_results(rerun, archive, keep_archived=True)
    assert [str(p) for p in summary.kept_archived] == ["results/synth/benchmarks/train_1.tsv"]
    assert [str(p) for p in summary.copied] == ["results/synth/ablations/interval_3/eval_N4.csv"]
    assert (archive / "results/synth/benchmarks/train_1.tsv").read_bytes() == timing
