"""Segmentation metrics from one confusion matrix (dataset-level, as mmsegmentation computes them).

Every score g2a reports comes from a confusion matrix accumulated over *all* pixels of a split
(rows = target class, columns = predicted class, ignore pixels excluded):

- IoU_k = TP_k / (TP_k + FP_k + FN_k); NaN where the union is 0 (class absent from targets and predictions);
- mIoU = mean of IoU_k over the classes with a non-zero union (NaN skipped); a class that appears only in the
  predictions has union > 0 and TP = 0, so it scores 0 and counts;
- pixel accuracy = trace / total;
- RAI (paper, appendix) = (Acc1 - Acc2) / Acc2, Acc2 being the Ground-only baseline.

This is *not* torchmetrics' per-image-averaged MeanIoU nor smp's "macro" IoU (which scores absent classes 0).
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

import numpy as np

from g2a.errors import DataError

if TYPE_CHECKING:  # torch is imported where tensors are counted: the tables' jobs (RAI, means) go without it
    import torch

    ArrayLike = torch.Tensor | np.ndarray


def _check_shapes(pred: ArrayLike, target: ArrayLike) -> None:
    if tuple(pred.shape) != tuple(target.shape):
        raise ValueError(f"pred shape {tuple(pred.shape)} differs from target shape {tuple(target.shape)}")


def _range_error(what: str, low: int, high: int, num_classes: int, ignore_index: int | None) -> DataError:
    ignore = f" and not the ignore index {ignore_index}" if ignore_index is not None else ""
    return DataError(
        f"{what} values span {low}..{high}, outside the class ids 0..{num_classes - 1}{ignore}",
        fix="check num_classes and ignore_index against the data set's labels",
    )


def _confusion_torch(pred: torch.Tensor, target: torch.Tensor, num_classes: int,
                     ignore_index: int | None) -> np.ndarray:
    import torch

    target = target.reshape(-1).long()
    pred = pred.reshape(-1).to(device=target.device).long()
    if ignore_index is not None:
        keep = target != ignore_index
        target, pred = target[keep], pred[keep]
    if target.numel() == 0:
        return np.zeros((num_classes, num_classes), dtype=np.int64)
    bounds = torch.stack([target.min(), target.max(), pred.min(), pred.max()]).tolist()
    if bounds[0] < 0 or bounds[1] >= num_classes:
        raise _range_error("target", bounds[0], bounds[1], num_classes, ignore_index)
    if bounds[2] < 0 or bounds[3] >= num_classes:
        raise _range_error("prediction", bounds[2], bounds[3], num_classes, None)
    counts = torch.bincount(target * num_classes + pred, minlength=num_classes * num_classes)
    return counts.reshape(num_classes, num_classes).cpu().numpy().astype(np.int64)


def _confusion_numpy(pred: np.ndarray, target: np.ndarray, num_classes: int,
                     ignore_index: int | None) -> np.ndarray:
    target = np.asarray(target).reshape(-1).astype(np.int64)
    pred = np.asarray(pred).reshape(-1).astype(np.int64)
    if ignore_index is not None:
        keep = target != ignore_index
        target, pred = target[keep], pred[keep]
    if target.size == 0:
        return np.zeros((num_classes, num_classes), dtype=np.int64)
    if target.min() < 0 or target.max() >= num_classes:
        raise _range_error("target", int(target.min()), int(target.max()), num_classes, ignore_index)
    if pred.min() < 0 or pred.max() >= num_classes:
        raise _range_error("prediction", int(pred.min()), int(pred.max()), num_classes, None)
    counts = np.bincount(target * num_classes + pred, minlength=num_classes * num_classes)
    return counts.reshape(num_classes, num_classes).astype(np.int64)


def confusion_matrix(pred: ArrayLike, target: ArrayLike, num_classes: int,
                     ignore_index: int | None) -> np.ndarray:
    """(C, C) int64 counts, rows = target class, columns = predicted class; target == ignore_index is skipped.

    `pred` and `target` hold class ids (not logits) of the same shape, as torch tensors (any device; the
    counting runs there, one bincount, no Python loop over pixels) or numpy arrays. A target value that is
    neither a class id nor the ignore index, or a prediction outside 0..C-1, raises DataError.
    """
    if num_classes < 1:
        raise ValueError(f"num_classes must be >= 1, got {num_classes}")
    _check_shapes(pred, target)
    torch = sys.modules.get("torch")  # not imported: neither can be a tensor
    if torch is not None and (isinstance(pred, torch.Tensor) or isinstance(target, torch.Tensor)):
        pred_t = pred if isinstance(pred, torch.Tensor) else torch.from_numpy(np.asarray(pred))
        target_t = target if isinstance(target, torch.Tensor) else torch.from_numpy(np.asarray(target))
        return _confusion_torch(pred_t.detach(), target_t.detach(), num_classes, ignore_index)
    return _confusion_numpy(pred, target, num_classes, ignore_index)


class ConfusionMatrix:
    """Accumulates one confusion matrix over batches: `update(pred, target)`, then read `.matrix`."""

    def __init__(self, num_classes: int, ignore_index: int | None) -> None:
        self.num_classes = num_classes
        self.ignore_index = ignore_index
        self._matrix = np.zeros((num_classes, num_classes), dtype=np.int64)

    def update(self, pred: ArrayLike, target: ArrayLike) -> None:
        """Add the counts of one batch (class-id maps of equal shape)."""
        self._matrix += confusion_matrix(pred, target, self.num_classes, self.ignore_index)

    def reset(self) -> None:
        """Forget everything counted so far."""
        self._matrix[...] = 0

    @property
    def matrix(self) -> np.ndarray:
        """A copy of the accumulated (C, C) int64 matrix (rows = target, columns = prediction)."""
        return self._matrix.copy()


def _as_matrix(cm: np.ndarray) -> np.ndarray:
    cm = np.asarray(cm)
    if cm.ndim != 2 or cm.shape[0] != cm.shape[1]:
        raise ValueError(f"a confusion matrix must be square (C, C), got shape {cm.shape}")
    return cm.astype(np.float64)


def iou_per_class(cm: np.ndarray) -> np.ndarray:
    """IoU of each class, TP / (TP + FP + FN); NaN where the union is 0."""
    cm = _as_matrix(cm)
    tp = np.diag(cm)
    union = cm.sum(axis=0) + cm.sum(axis=1) - tp
    iou = np.full(tp.shape, np.nan)
    np.divide(tp, union, out=iou, where=union > 0)
    return iou


def mean_iou(cm: np.ndarray) -> float:
    """Mean IoU over the classes with a non-zero union (NaN if there is none)."""
    iou = iou_per_class(cm)
    valid = ~np.isnan(iou)
    return float(iou[valid].mean()) if valid.any() else float("nan")


def pixel_accuracy(cm: np.ndarray) -> float:
    """Fraction of counted (non-ignored) pixels predicted correctly (NaN if none were counted)."""
    cm = _as_matrix(cm)
    total = cm.sum()
    return float(np.trace(cm) / total) if total > 0 else float("nan")


def rai(acc: float, baseline: float) -> float:
    """Relative accuracy improvement (paper, appendix): (acc - baseline) / baseline; NaN for a baseline of 0 (or
    below), where it is undefined: a table shows it as a dash rather than stopping."""
    if not baseline > 0:
        return float("nan")
    return float((acc - baseline) / baseline)
