"""Pseudo-label quality: a label shard's mIoU against the true labels of the frames it labels."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from fixtures import AIRSIM_CLASSES, fixture_config, make_airs_fixture, make_airsim_fixture, write_config

from g2a.cli import main
from g2a.data.shard import write_label_shard
from g2a.data.store import read_frame_store
from g2a.errors import DataError, StaleInputError
from g2a.evaluate import evaluate_shard, pseudolabel_quality_table
from g2a.metrics import mean_iou
from g2a.report import markdown_table


def _prepared(tmp_path: Path, layout: str = "airsim") -> tuple[Path, Path]:
    """(config, frames folder) of a prepared three-height fixture."""
    make = make_airsim_fixture if layout == "airsim" else make_airs_fixture
    root = make(tmp_path / layout, heights=(1, 2, 3), frames=4, size=(24, 40))
    config = write_config(tmp_path / "config.yaml",
                          fixture_config(root, layout, resolution=(24, 40), results=tmp_path / "results"))
    frames = tmp_path / "frames"
    assert main(["prepare", "--config", str(config), "--dataset", "fixture", "--out", str(frames)]) == 0
    return config, frames


def _shard(path: Path, store: Path, labels: np.ndarray, height: float) -> Path:
    """A shard of `labels` for `store`, with the attributes `g2a pseudolabel` records."""
    attrs = read_frame_store(store).attrs
    return write_label_shard(path, labels, {"frame_store": str(store), "height": height,
                                            "frame_store_sha256": attrs["content_sha256"]})


def _confusion_miou(predicted: np.ndarray, truth: np.ndarray, num_classes: int, ignore: int) -> float:
    """mIoU by counting every pixel in a loop: an independent reference."""
    cm = np.zeros((num_classes, num_classes), dtype=np.int64)
    for p, t in zip(predicted.ravel(), truth.ravel(), strict=True):
        if t != ignore and p != ignore:
            cm[t, p] += 1
    return mean_iou(cm)


def test_true_labels_as_a_shard_score_one_and_corrupted_ones_match_a_reference(tmp_path: Path) -> None:
    _, frames = _prepared(tmp_path)
    store = read_frame_store(frames / "uav02.h5")
    classes = [f"c{k}" for k in range(9)]
    perfect = evaluate_shard(_shard(tmp_path / "X2_by_N1.h5", frames / "uav02.h5", store.labels, 2.0), classes)
    assert perfect["miou"] == pytest.approx(1.0) and perfect["pixel_accuracy"] == pytest.approx(1.0)
    assert perfect["coverage"] == pytest.approx(1.0) and perfect["frames"] == 4 and perfect["height"] == 2.0

    rng = np.random.default_rng(1)
    noisy = store.labels.copy()
    flip = rng.random(noisy.shape) < 0.3
    noisy[flip] = rng.integers(0, 9, size=int(flip.sum()))
    noisy[0, :4] = 9  # unlabelled pixels (a confidence threshold): not counted, and less coverage
    row = evaluate_shard(_shard(tmp_path / "X2_by_N2.h5", frames / "uav02.h5", noisy, 2.0), classes)
    assert row["miou"] == pytest.approx(_confusion_miou(noisy, store.labels, 9, 9))
    assert 0.3 < row["miou"] < 0.95
    labelled = store.labels != 9
    assert row["coverage"] == pytest.approx((labelled & (noisy != 9)).sum() / labelled.sum())
    assert row["coverage"] < 1.0


def test_the_cli_writes_rows_with_provenance_and_a_table_per_height(tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    config, frames = _prepared(tmp_path)
    truth2, truth3 = (read_frame_store(frames / f"uav0{h}.h5").labels for h in (2, 3))
    wrong2 = (truth2 + 1) % 9  # N_1's labels of height 2: every pixel wrong
    shards = [_shard(tmp_path / "X2_by_N1.h5", frames / "uav02.h5", wrong2, 2.0),
              _shard(tmp_path / "X3_by_N2.h5", frames / "uav03.h5", truth3, 3.0),
              _shard(tmp_path / "X2_by_N2.h5", frames / "uav02.h5", truth2, 2.0)]
    out, markdown = tmp_path / "quality.csv", tmp_path / "quality.md"
    args = ["eval-shards", "--config", str(config), "--dataset", "fixture", "--out", str(out),
            "--markdown", str(markdown)]
    assert main([*args, *[a for s in shards for a in ("--shard", str(s))]]) == 0
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# g2a provenance:") and all(str(s) in lines[0] for s in shards)
    record = json.loads(lines[0].removeprefix("# g2a provenance: "))
    assert json.loads(record["config_json"]) == {"dataset": "fixture", "classes": list(AIRSIM_CLASSES)}  # its columns
    rows = list(csv.DictReader(lines[1:]))
    assert [r["shard"] for r in rows] == ["X2_by_N1", "X3_by_N2", "X2_by_N2"]
    assert float(rows[0]["miou"]) == 0.0 and float(rows[1]["miou"]) == pytest.approx(1.0)
    assert "iou_Plant" in rows[0]
    text = markdown.read_text()
    assert "| N2 | 2 m | 0.000 | 1.000 | 1.000 | 1.000 | 0.000 |" in text  # N_2 corrected its teacher's labels
    assert "| N3 | 3 m | 1.000 | — | — | — | — |" in text  # the last height has no re-label
    assert text.splitlines()[-1] == "| all |  |  |  | 1.000 |  | 0.000 |"
    capsys.readouterr()
    assert main(["provenance", str(out)]) == 0  # the shards as recorded are the shards on disk
    traced = capsys.readouterr().out
    assert all(str(s) in traced for s in shards) and "CHANGED" not in traced and "missing" not in traced
    renamed = tmp_path / "labels_of_uav02.h5"  # not a chain's name: the table cannot say its stage
    renamed.write_bytes(shards[0].read_bytes())
    out.unlink()
    capsys.readouterr()
    assert main([*args, "--shard", str(shards[0]), "--shard", str(renamed)]) == 2
    err = capsys.readouterr().err
    assert "labels_of_uav02.h5" in err and "X<i>_by_N<j>.h5" in err and "Traceback" not in err
    assert not out.exists()  # refused before any work


def test_a_shard_of_another_store_or_of_unlabelled_frames_is_refused(tmp_path: Path) -> None:
    _, frames = _prepared(tmp_path)
    labels = read_frame_store(frames / "uav02.h5").labels
    stale = write_label_shard(tmp_path / "X2_by_N1.h5", labels, {
        "frame_store": str(frames / "uav02.h5"), "height": 2.0, "frame_store_sha256": "0" * 64})
    with pytest.raises(StaleInputError, match="X2_by_N1.h5"):
        evaluate_shard(stale, [f"c{k}" for k in range(9)])
    missing = write_label_shard(tmp_path / "X3_by_N2.h5", labels, {
        "frame_store": str(tmp_path / "gone.h5"), "height": 3.0, "frame_store_sha256": "0" * 64})
    with pytest.raises(DataError, match="gone.h5") as refused:
        evaluate_shard(missing, [f"c{k}" for k in range(9)])
    assert "delete" not in str(refused.value)  # the shard may be sound: run from the workflow's folder

    _, airs_frames = _prepared(tmp_path / "airs", layout="airs")
    unlabelled = airs_frames / "uav02.h5"
    shape = read_frame_store(unlabelled).images.shape[:3]
    shard = _shard(tmp_path / "X2_by_N1_airs.h5", unlabelled, np.zeros(shape, np.uint8), 2.0)
    with pytest.raises(DataError, match="no true labels"):
        evaluate_shard(shard, [f"c{k}" for k in range(13)])
    good = _shard(tmp_path / "X2_by_N1_fixture.h5", frames / "uav02.h5", labels, 2.0)
    with pytest.raises(StaleInputError, match="labels frames of data set 'fixture', not 'airs'"):
        evaluate_shard(good, [f"c{k}" for k in range(13)], "airs")  # 13 class names over 9 classes' scores
    assert evaluate_shard(good, [f"c{k}" for k in range(9)], "fixture")["miou"] == pytest.approx(1.0)


def test_the_table_walks_each_stage_s_labels_through_training_and_one_height_up() -> None:
    rows = [{"shard": "X2_by_N1", "height": 2.0, "miou": 0.5}, {"shard": "X2_by_N2", "height": 2.0, "miou": 0.6},
            {"shard": "X3_by_N2", "height": 3.0, "miou": 0.45}, {"shard": "X3_by_N3", "height": 3.0, "miou": 0.5},
            {"shard": "X4_by_N3", "height": 4.0, "miou": 0.3}]
    table = pseudolabel_quality_table(rows)
    assert [r["stage"] for r in table] == ["N2", "N3", "N4", "all"]
    assert table[0]["change"] == pytest.approx(0.1) and table[0]["X_(i+1) by N_i"] == 0.45
    assert table[0]["step"] == pytest.approx(-0.15)
    assert table[1]["change"] == pytest.approx(0.05) and table[1]["step"] == pytest.approx(-0.2)
    assert table[2]["X_i by N_(i-1)"] == 0.3 and math.isnan(table[2]["X_i by N_i"]) and math.isnan(table[2]["step"])
    assert "| N4 | 4 m | 0.300 | — | — | — | — |" in markdown_table(table)  # no re-label or height above it
    # the last row adds each stage's change and step up (not the last one, not their mean)
    assert table[3]["change"] == pytest.approx(0.15) and table[3]["step"] == pytest.approx(-0.35)
    with pytest.raises(ValueError, match="not a chain's shard name"):
        pseudolabel_quality_table([{"shard": "labels", "height": 2.0, "miou": 0.5}])


def test_a_shard_scores_what_its_producer_scores_on_the_same_frames(tmp_path: Path) -> None:
    """Two code paths, one number: X_2 by N_1 against the truth is N_1's eval on the frames X_2 labels."""
    config, frames = _prepared(tmp_path)
    common = ["--config", str(config), "--threads", "1", "--no-progress"]
    n1, shard, evaluated = tmp_path / "N1.pt", tmp_path / "X2_by_N1.h5", tmp_path / "eval_N1.csv"
    assert main(["train", *common, "--stage", "N1", "--labelled", str(frames / "car00.h5"), "--settings",
                 '{"unlabelled_loss": "none", "iterations": 3, "batch_labelled": 2}', "--out", str(n1)]) == 0
    assert main(["pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(frames / "uav02.h5"),
                 "--height", "2", "--out", str(shard)]) == 0
    assert main(["eval", *common, "--checkpoint", str(n1), "--target", f"uav02:2:{frames / 'uav02.h5'}",
                 "--out", str(evaluated)]) == 0
    row = next(csv.DictReader(evaluated.read_text().splitlines()[1:]))
    classes = [f"c{k}" for k in range(9)]
    assert evaluate_shard(shard, classes)["miou"] == pytest.approx(float(row["miou"]), abs=1e-6)
