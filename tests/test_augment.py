"""g2a.augment: the `train.scale` augmentation of labelled samples (beyond the paper), the flip, colour jitter
and blur."""

from __future__ import annotations

import pytest
import torch

from g2a.augment import IMAGENET_MEAN, color_jitter, gaussian_blur, random_hflip, random_scale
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
    upsampled = torch.nn.functional.interpolate(images, scale_factor=2, mode="bilinear", align_corners=False)
    for k in range(labels.shape[0]):
        crops = [(y, x) for y in range(height + 1) for x in range(width + 1)
                 if torch.equal(out_labels[k], enlarged[k, y:y + height, x:x + width])]
        assert crops, f"sample {k} is no crop of its 2x enlargement"
        assert any(torch.allclose(out_images[k], upsampled[k, :, y:y + height, x:x + width], atol=1e-6)
                   for y, x in crops), f"sample {k}'s image is not cropped where its labels are"


def test_the_crop_sits_at_a_random_offset() -> None:
    """Over samples and seeds the 2x crop starts at more than one place (the offset is drawn, not 0)."""
    images, labels = _batch(batch=8)
    starts = set()
    upsampled = torch.nn.functional.interpolate(images, scale_factor=2, mode="bilinear", align_corners=False)
    for seed in range(3):
        out_images, _ = random_scale(images, labels, (2.0, 2.0), IGNORE, torch.Generator().manual_seed(seed))
        for k in range(images.shape[0]):
            starts |= {(y, x) for y in range(9) for x in range(13)
                       if torch.allclose(out_images[k], upsampled[k, :, y:y + 8, x:x + 12], atol=1e-6)}
    assert len(starts) > 3


def test_hflip_mirrors_the_labels_with_their_images() -> None:
    """Some samples flipped, some not, and each label map goes the way of its image."""
    generator = torch.Generator().manual_seed(0)
    labels = torch.randint(0, IGNORE, (16, 5, 7), generator=generator)
    images = (labels.float() / 255).unsqueeze(1).repeat(1, 3, 1, 1)  # the labels written into the pixels
    out_images, out_labels = random_hflip(images, labels, torch.Generator().manual_seed(4))
    flipped = [bool(torch.equal(out_labels[k], labels[k].flip(-1))) for k in range(16)]
    assert any(flipped) and not all(flipped)
    assert torch.equal((out_images[:, 0] * 255).round().long(), out_labels)
    assert all(torch.equal(out_labels[k], labels[k]) for k in range(16) if not flipped[k])


def test_colour_jitter_draws_a_factor_per_sample_within_its_range_and_zero_is_the_identity() -> None:
    """Brightness s multiplies each sample by a factor of its own in [1 − s, 1 + s]; (0, 0, 0) changes nothing."""
    images = torch.full((8, 3, 4, 4), 0.5)
    out = color_jitter(images, 0.5, 0.0, 0.0, torch.Generator().manual_seed(0))
    per_sample = out.flatten(1)
    assert torch.allclose(per_sample, per_sample[:, :1].expand_as(per_sample))  # one factor a sample
    values = per_sample[:, 0]
    assert float(values.min()) >= 0.25 - 1e-6 and float(values.max()) <= 0.75 + 1e-6
    assert len(set(values.tolist())) == 8
    assert torch.equal(color_jitter(images.clone(), 0.0, 0.0, 0.0, torch.Generator().manual_seed(0)), images)


def test_gaussian_blur_blurs_with_its_probability() -> None:
    """Probability 0 leaves every sample as it was, 1 blurs every one (a lone bright pixel spreads)."""
    images = torch.zeros(4, 3, 9, 9)
    images[:, :, 4, 4] = 1.0
    kept = gaussian_blur(images, torch.Generator().manual_seed(0), probability=0.0)
    assert torch.allclose(kept, images)
    blurred = gaussian_blur(images, torch.Generator().manual_seed(0), probability=1.0)
    assert bool((blurred[:, :, 4, 4] < 1.0).all()) and bool((blurred[:, :, 4, 5] > 0.0).all())
    assert torch.allclose(blurred.sum(dim=(2, 3)), torch.ones(4, 3), atol=1e-5)  # it moves light, not adds it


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
