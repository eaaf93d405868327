"""Confusion matrix and scores against an independent brute-force count."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from g2a.errors import DataError
from g2a.metrics import (
    ConfusionMatrix,
    confusion_matrix,
    iou_per_class,
    mean_iou,
    pixel_accuracy,
    rai,
)

IGNORE = 255


def brute_force_iou(pred: np.ndarray, target: np.ndarray, num_classes: int, ignore: int) -> list[float]:
    """Per-class IoU from explicit TP/FP/FN masks (NaN when a class is absent from both)."""
    valid = target != ignore
    scores = []
    for k in range(num_classes):
        tp = np.sum((pred == k) & (target == k) & valid)
        fp = np.sum((pred == k) & (target != k) & valid)
        fn = np.sum((pred != k) & (target == k) & valid)
        union = tp + fp + fn
        scores.append(float("nan") if union == 0 else tp / union)
    return scores


def random_maps(seed: int, num_classes: int,
                shape: tuple[int, ...] = (4, 17, 23)) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    target = rng.integers(0, num_classes, size=shape)
    target[rng.random(shape) < 0.2] = IGNORE
    pred = np.where(rng.random(shape) < 0.6, np.where(target == IGNORE, 0, target),
                    rng.integers(0, num_classes, size=shape))
    return pred, target


def test_confusion_matrix_matches_brute_force_counts():
    pred, target = random_maps(0, 6)
    cm = confusion_matrix(pred, target, 6, IGNORE)
    assert cm.dtype == np.int64 and cm.shape == (6, 6)
    for i in range(6):
        for j in range(6):
            assert cm[i, j] == np.sum((target == i) & (pred == j))
    assert cm.sum() == np.sum(target != IGNORE)


def test_iou_matches_brute_force_numpy_and_torch():
    pred, target = random_maps(1, 7)
    expected = brute_force_iou(pred, target, 7, IGNORE)
    for p, t in [(pred, target), (torch.from_numpy(pred), torch.from_numpy(target))]:
        cm = confusion_matrix(p, t, 7, IGNORE)
        np.testing.assert_allclose(iou_per_class(cm), expected)
        assert mean_iou(cm) == pytest.approx(np.nanmean(expected))
        valid = target != IGNORE
        assert pixel_accuracy(cm) == pytest.approx(np.mean(pred[valid] == target[valid]))


def test_torch_and_numpy_agree_for_uint8_and_long():
    pred, target = random_maps(2, 5)
    a = confusion_matrix(pred.astype(np.uint8), target.astype(np.uint8), 5, IGNORE)
    b = confusion_matrix(torch.from_numpy(pred), torch.from_numpy(target.astype(np.uint8)), 5, IGNORE)
    np.testing.assert_array_equal(a, b)


def test_absent_class_is_nan_and_skipped():
    target = np.array([[0, 0, 1, 1]])
    pred = np.array([[0, 0, 1, 0]])
    cm = confusion_matrix(pred, target, 4, IGNORE)  # classes 2 and 3 absent from both
    iou = iou_per_class(cm)
    assert np.isnan(iou[2]) and np.isnan(iou[3])
    assert iou[0] == pytest.approx(2 / 3) and iou[1] == pytest.approx(1 / 2)
    assert mean_iou(cm) == pytest.approx((2 / 3 + 1 / 2) / 2)


def test_class_only_in_prediction_scores_zero_and_counts():
    target = np.array([[0, 0, 0, 0]])
    pred = np.array([[0, 0, 0, 2]])
    cm = confusion_matrix(pred, target, 3, IGNORE)
    iou = iou_per_class(cm)
    assert iou[2] == 0.0 and np.isnan(iou[1])
    assert mean_iou(cm) == pytest.approx((3 / 4 + 0.0) / 2)


def test_ignore_pixels_are_excluded_whatever_the_prediction():
    target = np.array([[0, IGNORE, IGNORE, 1]])
    pred = np.array([[0, 1, 2, 1]])
    cm = confusion_matrix(pred, target, 3, IGNORE)
    assert cm.sum() == 2
    assert mean_iou(cm) == 1.0 and pixel_accuracy(cm) == 1.0


def test_all_ignored_gives_empty_matrix_and_nan():
    target = np.full((2, 3), IGNORE)
    cm = confusion_matrix(np.zeros((2, 3), dtype=np.int64), target, 3, IGNORE)
    assert cm.sum() == 0 and math.isnan(mean_iou(cm)) and math.isnan(pixel_accuracy(cm))


def test_accumulation_over_batches_equals_one_shot():
    pred, target = random_maps(3, 9, shape=(6, 11, 13))
    acc = ConfusionMatrix(9, IGNORE)
    for b in range(6):
        acc.update(torch.from_numpy(pred[b : b + 1]), torch.from_numpy(target[b : b + 1]))
    np.testing.assert_array_equal(acc.matrix, confusion_matrix(pred, target, 9, IGNORE))
    acc.reset()
    assert acc.matrix.sum() == 0


def test_dataset_level_miou_differs_from_per_image_mean():
    # image 1: class 0 perfect (1 pixel); image 2: class 0 mostly wrong (many pixels)
    t1, p1 = np.array([[0]]), np.array([[0]])
    t2, p2 = np.zeros((1, 9), dtype=np.int64), np.array([[0] + [1] * 8])
    acc = ConfusionMatrix(2, IGNORE)
    acc.update(p1, t1)
    acc.update(p2, t2)
    expected = brute_force_iou(np.concatenate([p1.ravel(), p2.ravel()]),
                               np.concatenate([t1.ravel(), t2.ravel()]), 2, IGNORE)
    assert mean_iou(acc.matrix) == pytest.approx(np.nanmean(expected)) == pytest.approx(0.1)
    per_image = []
    for p, t in ((p1, t1), (p2, t2)):
        one = ConfusionMatrix(2, IGNORE)
        one.update(p, t)
        per_image.append(mean_iou(one.matrix))
    assert np.mean(per_image) == pytest.approx((1 + 1 / 18) / 2)  # what a per-image average would report
    assert mean_iou(acc.matrix) < np.mean(per_image) - 0.4


def test_out_of_range_labels_are_reported():
    with pytest.raises(DataError, match="target"):
        confusion_matrix(np.array([0, 1]), np.array([0, 7]), 3, IGNORE)
    with pytest.raises(DataError, match="prediction"):
        confusion_matrix(torch.tensor([0, 5]), torch.tensor([0, 1]), 3, IGNORE)
    with pytest.raises(ValueError, match="shape"):
        confusion_matrix(np.zeros((2, 2)), np.zeros((2, 3)), 3, IGNORE)


def test_rai():
    assert rai(0.55, 0.5) == pytest.approx(0.1)
    assert rai(0.4, 0.5) == pytest.approx(-0.2)
    assert math.isnan(rai(0.3, 0.0))  # undefined: a dash in the tables
