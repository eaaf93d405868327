"""Evaluate a checkpoint on labelled frame stores: one confusion matrix per sequence -> IoU, mIoU."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from g2a.data.store import read_frame_store
from g2a.device import resolve_precision
from g2a.inference import model_from_checkpoint, predict_batches
from g2a.io import atomic_path, sha256_file
from g2a.metrics import ConfusionMatrix, iou_per_class, mean_iou, pixel_accuracy
from g2a.models import check_compatible
from g2a.provenance import provenance_attrs


@dataclass(frozen=True)
class EvalTarget:
    """One evaluated sequence: its name, height (NaN for the random-height test) and frame store."""

    sequence: str
    height: float
    store: Path


def evaluate(checkpoint: Path, targets: list[EvalTarget], *, device: torch.device, batch_size: int = 32,
             amp: str | None = None, progress: bool = True) -> list[dict[str, Any]]:
    """A row per target: height, frames, mIoU, pixel accuracy and IoU per class (`amp`: autocast on CUDA)."""
    precision = resolve_precision(amp, device, key="eval.amp")
    model, provenance = model_from_checkpoint(checkpoint, device)
    classes = list(provenance["classes"])
    rows = []
    for target in tqdm(targets, desc=f"eval {checkpoint.stem}", unit="seq", disable=not progress):
        frames = read_frame_store(target.store)
        if frames.labels is None:
            raise ValueError(f"{target.store} has no labels to evaluate against")
        check_compatible(provenance, num_classes=int(frames.attrs["num_classes"]),
                         dataset=str(frames.attrs["dataset"]), path=checkpoint)
        matrix = ConfusionMatrix(len(classes), int(frames.attrs["ignore_index"]))
        start = 0
        for predicted, _ in predict_batches(model, frames.images, batch_size, device, precision=precision):
            matrix.update(predicted, frames.labels[start:start + len(predicted)])
            start += len(predicted)
        rows.append(_row(target, len(frames.images), matrix.matrix, classes))
    return rows


def _row(target: EvalTarget, frames: int, matrix: np.ndarray, classes: list[str]) -> dict[str, Any]:
    row: dict[str, Any] = {"sequence": target.sequence, "height": target.height, "frames": frames,
                           "miou": mean_iou(matrix), "pixel_accuracy": pixel_accuracy(matrix)}
    row.update({f"iou_{name}": value for name, value in zip(classes, iou_per_class(matrix), strict=True)})
    return row


def write_eval_csv(path: Path, rows: list[dict[str, Any]], checkpoint: Path, model_name: str) -> Path:
    """Write the rows as CSV; a first `#` line records the provenance (read with comment='#')."""
    attrs = provenance_attrs(kind="eval", config={"model": model_name},
                             inputs={str(checkpoint): sha256_file(checkpoint)})
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        handle.write(f"# g2a provenance: {json.dumps(attrs, sort_keys=True)}\n")
        writer = csv.DictWriter(handle, fieldnames=["model", *rows[0].keys()])
        writer.writeheader()
        for row in rows:
            writer.writerow({"model": model_name, **{k: _fmt(v) for k, v in row.items()}})
    return path


def _fmt(value: Any) -> Any:
    if isinstance(value, float):
        return "" if np.isnan(value) else f"{value:.6f}"
    return value
