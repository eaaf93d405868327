"""Batched inference: the plain forward pass and the labeller's test-time augmentation (pseudolabel.scales/hflip)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from g2a.augment import normalize, to_float
from g2a.inference import predict_batches
from g2a.models import forward_padded

CPU = torch.device("cpu")


class Lopsided(nn.Module):
    """A 3x3 convolution with random weights: outputs vary across the frame and are not mirror-symmetric."""

    def __init__(self, classes: int = 4, kernel: int = 3) -> None:
        super().__init__()
        torch.manual_seed(0)
        self.conv = nn.Conv2d(3, classes, kernel, padding=kernel // 2, padding_mode="reflect")

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.conv(x) * 10


def _frames(shape: tuple[int, int, int] = (3, 32, 64)) -> np.ndarray:
    return np.random.default_rng(0).integers(0, 256, size=(*shape, 3), dtype=np.uint8)


def _labels(model: nn.Module, images: np.ndarray, **views: object) -> tuple[np.ndarray, np.ndarray]:
    batches = list(predict_batches(model, images, 2, CPU, with_confidence=True, **views))
    return np.concatenate([b[0] for b in batches]), np.concatenate([b[1] for b in batches])


def test_plain_labels_are_the_argmax_of_one_forward_pass() -> None:
    model, images = Lopsided().eval(), _frames()
    with torch.inference_mode():
        logits = forward_padded(model, normalize(to_float(torch.from_numpy(images))))
    labels, top = _labels(model, images)
    assert (labels == logits.argmax(1).numpy()).all()
    assert np.allclose(top, logits.softmax(1).amax(1).numpy(), atol=1e-6)  # batches of 2 against one of 3


def test_mirrored_views_make_the_labels_mirror_equivariant() -> None:
    model, images = Lopsided().eval(), _frames()
    mirrored = np.ascontiguousarray(images[:, :, ::-1])
    plain, _ = _labels(model, images)
    assert not (_labels(model, mirrored)[0] == plain[:, :, ::-1]).all()  # the model alone is not
    labels, top = _labels(model, images, hflip=True)
    labels_m, top_m = _labels(model, mirrored, hflip=True)
    assert (labels_m == labels[:, :, ::-1]).all()
    assert np.array_equal(top_m, top[:, :, ::-1])


def test_identical_views_average_to_the_plain_labels() -> None:
    model, images = Lopsided().eval(), _frames()
    plain, top = _labels(model, images)
    labels, top_twice = _labels(model, images, scales=(1.0, 1.0))
    assert (labels == plain).all()
    assert np.allclose(top_twice, top, atol=1e-6)


@pytest.mark.parametrize("scales", [(1.0, 1.5), (0.75, 1.0, 1.25)])
def test_zoomed_views_are_resized_back_onto_the_frame(scales: tuple[float, ...]) -> None:
    """A per-pixel model on a frame of flat 16x16 blocks: a zoomed view labels each block's inside as it is."""
    model = Lopsided(kernel=1).eval()
    blocks = np.random.default_rng(1).integers(0, 256, size=(2, 3, 5, 3), dtype=np.uint8)
    images = np.ascontiguousarray(blocks.repeat(16, axis=1).repeat(16, axis=2))  # (2, 48, 80, 3)
    plain, top = _labels(model, images)
    labels, top_zoomed = _labels(model, images, scales=scales)
    assert labels.shape == plain.shape == images.shape[:3]
    rows, cols = ((np.arange(n) % 16 >= 3) & (np.arange(n) % 16 <= 12) for n in (48, 80))  # 3 px from edges
    inside = rows[:, None] & cols[None, :]
    assert (labels[:, inside] == plain[:, inside]).all()
    assert np.allclose(top_zoomed[:, inside], top[:, inside], atol=1e-5)
    assert not np.allclose(top_zoomed, top, atol=1e-5)  # at the blocks' edges the views differ
