"""g2a.augment.random_scale: the `train.scale` augmentation of labelled samples (beyond the paper)."""

from __future__ import annotations

import pytest
import torch

from g2a.augment import IMAGENET_MEAN, random_scale
from g2a.errors import ConfigError
from g2a.train.settings import stage_settings

IGNORE = 9


def _batch(batch: int = 3, height: int = 8, width: int = 12) -> tuple[torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(0)
    images = torch.rand(batch, 3, height, width, generator=generator)
    labels = torch.randint(0, IGNORE, (batch, height, width), generator=generator)
    return images, labels


def test_off_returns_the_batch_and_draws_nothing() -> None:
    images, labels = _batch()
    generator = torch.Generator().manual_seed(5)
    before = generator.get_state()
    out_images, out_labels = random_scale(images, labels, (1.0, 1.0), IGNORE, generator)
    assert out_images is images and out_labels is labels
    assert torch.equal(generator.get_state(), before), "a stage without scale draws what it drew before"


def test_half_size_pastes_the_shrunk_sample_into_mean_colour_and_ignore() -> None:
    images, labels = _batch()
    out_images, out_labels = random_scale(images, labels, (0.5, 0.5), IGNORE, torch.Generator().manual_seed(1))
    assert out_images.shape == images.shape and out_labels.shape == labels.shape
    for k in range(images.shape[0]):
        kept = (out_labels[k] != IGNORE).nonzero()
        (y0, x0), (y1, x1) = kept.min(dim=0).values.tolist(), kept.max(dim=0).values.tolist()
        assert (y1 - y0 + 1, x1 - x0 + 1) == (4, 6) and len(kept) == 24, "one block of half the frame's sides"
        assert torch.equal(out_labels[k, y0:y1 + 1, x0:x1 + 1], labels[k, ::2, ::2]), "labels: nearest"
        outside = out_labels[k] == IGNORE
        mean = torch.tensor(IMAGENET_MEAN).view(3, 1)
        assert torch.allclose(out_images[k][:, outside], mean.expand(3, int(outside.sum()))), "padding: mean colour"


def test_double_size_is_a_crop_of_the_enlarged_sample() -> None:
    images, labels = _batch(batch=2)
    out_images, out_labels = random_scale(images, labels, (2.0, 2.0), IGNORE, torch.Generator().manual_seed(2))
    assert not (out_labels == IGNORE).any(), "a crop adds no ignored pixels"
    enlarged = labels.repeat_interleave(2, dim=1).repeat_interleave(2, dim=2)
    height, width = labels.shape[1:]
    for k in range(labels.shape[0]):
        crops = [(y, x) for y in range(height + 1) for x in range(width + 1)
                 if torch.equal(out_labels[k], enlarged[k, y:y + height, x:x + width])]
        assert crops, f"sample {k} is no crop of its 2x enlargement"


def test_factors_vary_within_the_range_and_repeat_with_the_seed() -> None:
    images, labels = _batch(batch=16, height=20, width=30)
    first = random_scale(images, labels, (0.5, 1.0), IGNORE, torch.Generator().manual_seed(3))
    again = random_scale(images, labels, (0.5, 1.0), IGNORE, torch.Generator().manual_seed(3))
    assert all(torch.equal(a, b) for a, b in zip(first, again, strict=True))
    kept = (first[1] != IGNORE).flatten(1).sum(dim=1)
    assert int(kept.min()) >= 10 * 15 and int(kept.max()) <= 20 * 30
    assert len(set(kept.tolist())) > 4, "each sample draws its own factor"


@pytest.mark.parametrize("scale", [[0.0, 1.0], [1.2, 0.8], [-0.5, 1.0]])
def test_settings_refuse_a_scale_range_that_is_not_one(scale: list[float]) -> None:
    with pytest.raises(ConfigError, match=r"train\.scale"):
        stage_settings({"scale": scale})


def test_settings_read_the_scale_range_as_floats() -> None:
    assert stage_settings({"scale": [0.5, 1]}).scale == (0.5, 1.0)
    assert stage_settings({}).scale == (1.0, 1.0)
