"""Evaluate a checkpoint on labelled frame stores, or a label shard against its frames' true labels:
one confusion matrix per sequence (or shard) -> IoU, mIoU."""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from g2a.data.shard import check_shard_matches, read_label_shard
from g2a.data.store import read_frame_store, store_attrs
from g2a.device import Precision
from g2a.errors import DataError, StaleInputError
from g2a.inference import model_from_checkpoint, predict_batches
from g2a.io import atomic_path, sha256_file
from g2a.metrics import ConfusionMatrix, iou_per_class, mean_iou, pixel_accuracy
from g2a.models import check_compatible
from g2a.provenance import provenance_attrs, provenance_line


@dataclass(frozen=True)
class EvalTarget:
    """One evaluated sequence: its name, height (NaN for the random-height test) and frame store."""

    sequence: str
    height: float
    store: Path


def evaluate(checkpoint: Path, targets: list[EvalTarget], *, device: torch.device, batch_size: int = 32,
             precision: Precision | None = None, progress: bool = True,
             dataset_classes: Mapping[str, Sequence[str]] | None = None) -> list[dict[str, Any]]:
    """A row per target: height, frames, mIoU, pixel accuracy and IoU per class (`precision`: default fp32).

    Every target is checked before the first is evaluated: labelled, of the checkpoint's data set and class
    count (and, with `dataset_classes`, the config's class names of that data set, by name).
    """
    precision = precision or Precision(None, device.type)
    model, provenance = model_from_checkpoint(checkpoint, device)
    classes = list(provenance["classes"])
    for target in targets:
        attrs = store_attrs(target.store)
        if not attrs["labelled"]:
            raise DataError("frame store has no labels to evaluate against", path=target.store,
                            fix="evaluate on labelled frames (a flight height's test list or the test sequence)")
        check_compatible(provenance, num_classes=int(attrs["num_classes"]), dataset=str(attrs["dataset"]),
                         classes=(dataset_classes or {}).get(str(attrs["dataset"])), path=checkpoint)
    rows = []
    for target in tqdm(targets, desc=f"eval {checkpoint.stem}", unit="seq", disable=not progress):
        frames = read_frame_store(target.store)
        matrix = ConfusionMatrix(len(classes), int(frames.attrs["ignore_index"]))
        start = 0
        for predicted, _ in predict_batches(model, frames.images, batch_size, device, precision=precision):
            matrix.update(predicted, frames.labels[start:start + len(predicted)])
            start += len(predicted)
        rows.append(_row(target, len(frames.images), matrix.matrix, classes))
    return rows


def _row(target: EvalTarget, frames: int, matrix: np.ndarray, classes: Sequence[str]) -> dict[str, Any]:
    return {"sequence": target.sequence, "height": target.height, "frames": frames, **_scores(matrix, classes)}


def _scores(matrix: np.ndarray, classes: Sequence[str]) -> dict[str, float]:
    """mIoU, pixel accuracy and IoU per class (columns iou_<class>) of one confusion matrix."""
    scores = {"miou": mean_iou(matrix), "pixel_accuracy": pixel_accuracy(matrix)}
    scores.update({f"iou_{name}": value for name, value in zip(classes, iou_per_class(matrix), strict=True)})
    return scores


def write_eval_csv(path: Path, rows: list[dict[str, Any]], checkpoint: Path, model_name: str,
                   targets: Sequence[EvalTarget] = (), precision: Precision | None = None) -> Path:
    """Write the rows as CSV; a first `#` line records the provenance (read with comment='#'): the checkpoint,
    the frame stores evaluated on and the precision computed in."""
    from g2a.trace import current_hash  # a store's content hash, as `g2a provenance` checks it

    config = {"model": model_name, **({"precision": precision.label} if precision else {})}
    inputs = {str(checkpoint): sha256_file(checkpoint),
              **{str(target.store): current_hash(target.store) for target in targets}}
    attrs = provenance_attrs(kind="eval", config=config, inputs=inputs)
    return _write_rows(path, [{"model": model_name, **row} for row in rows], attrs)


def write_shard_quality_csv(path: Path, rows: list[dict[str, Any]], shards: Sequence[Path], dataset: str,
                            classes: Sequence[str]) -> Path:
    """Write `evaluate_shard` rows as CSV, a first `#` line recording the shards measured and the class names
    that head its IoU columns."""
    from g2a.trace import current_hash  # recorded as `g2a provenance` checks it (an HDF5 file's content hash)

    attrs = provenance_attrs(kind="shard_quality", config={"dataset": dataset, "classes": list(classes)},
                             inputs={str(shard): current_hash(shard) for shard in shards})
    return _write_rows(path, rows, attrs)


def _write_rows(path: Path, rows: list[dict[str, Any]], attrs: dict[str, Any]) -> Path:
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        handle.write(provenance_line(attrs))
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: _fmt(v) for k, v in row.items()})
    return path


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return "" if np.isnan(value) else f"{value:.6f}"
    return value


SHARD_NAME = re.compile(r"X(?P<height_index>\d+)_by_N(?P<producer>\d+)")


def evaluate_shard(path: Path, classes: Sequence[str], dataset: str | None = None) -> dict[str, Any]:
    """How right a label shard's pseudo-labels are: a row like `evaluate`'s, against its frame store's true labels
    (with `dataset`, refused unless its frames are of that data set, whose `classes` name the IoU columns).

    Pixels the shard leaves unlabelled (the ignore index, from `pseudolabel.confidence`) are not counted;
    `coverage` is the share of the frames' labelled pixels that the shard labels.
    """
    shard = read_label_shard(path)
    store = Path(str(shard.attrs.get("frame_store", "")))
    if not store.is_file():
        if store.is_absolute():
            raise DataError(f"the frame store it labels, {store}, is missing", path=path,
                            fix="rebuild it with the workflow (or g2a prepare)")
        raise DataError(f"the frame store it labels, {store}, is not found from {Path.cwd()}", path=path,
                        fix="run from the folder the workflow ran in (the shard names the store as its job did, "
                            "relative to it), or rebuild the store with the workflow (g2a prepare)")
    frames = read_frame_store(store)
    check_shard_matches(shard, path, frames.attrs)
    if dataset is not None and str(frames.attrs.get("dataset")) != dataset:
        raise StaleInputError(f"it labels frames of data set {frames.attrs.get('dataset')!r}, not {dataset!r}, "
                              "whose class names would head its IoU columns", path=path,
                              fix=f"give --dataset {frames.attrs.get('dataset')}, or shards of {dataset!r}")
    if frames.labels is None:
        raise DataError(f"its frame store {store} holds no true labels to measure the pseudo-labels against",
                        path=path, fix="measure shards of labelled flight frames only (the AirSim-Drone layout and "
                        "the synthetic default label them; AIRs-Street's unlabelled frames do not)")
    ignore_index = int(frames.attrs["ignore_index"])
    predicted, truth = shard.labels.copy(), frames.labels.copy()
    unlabelled = predicted == ignore_index
    predicted[unlabelled], truth[unlabelled] = 0, ignore_index  # not counted: the shard gives no label there
    counter = ConfusionMatrix(len(classes), ignore_index)
    counter.update(predicted, truth)
    matrix = counter.matrix
    labelled = int(np.count_nonzero(frames.labels != ignore_index))
    return {"shard": path.stem, "height": float(shard.attrs["height"]), "frames": len(frames),
            "coverage": float(matrix.sum() / labelled) if labelled else float("nan"), **_scores(matrix, classes)}


def pseudolabel_quality_table(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """A row per stage N_i of a chain, the walk of its labels' mIoU: X_i by N_{i-1} (the nearest-neighbour label
    N_i trains on), X_i by N_i (N_i's re-label), the change training made, X_{i+1} by N_i (N_i's label one height
    up, what N_{i+1} trains on) and the step, what that height costs N_i; a last row adds up the changes and
    the steps."""
    miou: dict[tuple[int, int], float] = {}
    heights: dict[int, float] = {}
    for row in rows:
        name = SHARD_NAME.fullmatch(str(row["shard"]))
        if name is None:
            raise ValueError(f"{row['shard']!r} is not a chain's shard name X<i>_by_N<j>")
        i, j = int(name["height_index"]), int(name["producer"])
        miou[i, j], heights[i] = float(row["miou"]), float(row["height"])
    nan = float("nan")
    table = []
    for i in sorted(heights):
        before, after, up = miou.get((i, i - 1), nan), miou.get((i, i), nan), miou.get((i + 1, i), nan)
        table.append({"stage": f"N{i}", "height": f"{heights[i]:g} m", "X_i by N_(i-1)": before,
                      "X_i by N_i": after, "change": after - before, "X_(i+1) by N_i": up, "step": up - after})
    changes, steps = ([r[k] for r in table if not np.isnan(r[k])] for k in ("change", "step"))
    if changes or steps:
        table.append({"stage": "all", "height": "", "X_i by N_(i-1)": "", "X_i by N_i": "",
                      "change": float(sum(changes)), "X_(i+1) by N_i": "", "step": float(sum(steps))})
    return table

