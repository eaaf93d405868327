"""Batched inference of a trained stage: rebuild its model from a checkpoint, predict frames."""

from __future__ import annotations

import json
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from g2a.augment import normalize, to_float
from g2a.device import Precision, to_device
from g2a.errors import ConfigError, StaleInputError
from g2a.models import build_model, forward_padded, load_checkpoint, load_trained_state
from g2a.train.settings import model_settings


def checkpoint_config(provenance: dict[str, Any]) -> dict[str, Any]:
    """The config fragment a checkpoint was trained with."""
    return json.loads(provenance.get("config_json", "{}"))


def model_from_checkpoint(path: Path, device: torch.device) -> tuple[nn.Module, dict[str, Any]]:
    """The eval-mode model stored in a g2a checkpoint, and the checkpoint's provenance."""
    state, provenance = load_checkpoint(path)
    try:  # the network its record names, as this g2a builds it
        settings = model_settings(checkpoint_config(provenance).get("model"))
        # the stored weights replace any initial weights: build without reading weights files again
        model = build_model(int(provenance["num_classes"]), encoder=settings.encoder, encoder_weights=None,
                            output_stride=settings.output_stride, decoder_channels=settings.decoder_channels)
    except ConfigError as error:
        raise StaleInputError(f"this g2a cannot build the network the checkpoint records: {error.message}",
                              path=path, fix="retrain it with this g2a (delete it: snakemake retrains it), or use "
                                             "the g2a version that made it") from None
    load_trained_state(model, state, path)
    model = model.to(device).eval()
    return model, provenance


def _resized(x: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    """`x` (B, C, H, W) resized bilinearly to `size` (unchanged when it already has it)."""
    if tuple(x.shape[-2:]) == size:
        return x
    return F.interpolate(x, size=size, mode="bilinear", align_corners=False)


def augmented_probabilities(model: nn.Module, x: torch.Tensor, scales: Sequence[float], hflip: bool,
                            precision: Precision) -> torch.Tensor:
    """Softmax of `model` averaged over the input rescaled by each of `scales` (and mirrored with `hflip`).

    Each view's logits are resized back to x's size (and mirrored back) before the softmax, so the mean is
    per pixel of x: test-time augmentation of the labeller, beyond the paper.
    """
    size = (int(x.shape[-2]), int(x.shape[-1]))
    total = torch.zeros((), device=x.device)
    views = 0
    for scale in scales:
        scaled = _resized(x, (max(1, round(size[0] * scale)), max(1, round(size[1] * scale))))
        for mirrored in ((False, True) if hflip else (False,)):
            view = scaled.flip(-1) if mirrored else scaled
            with precision.autocast():
                logits = forward_padded(model, view)
            logits = _resized(logits.float(), size)
            total = total + (logits.flip(-1) if mirrored else logits).softmax(dim=1)
            views += 1
    return total / views


@torch.inference_mode()
def predict_batches(model: nn.Module, images_u8: np.ndarray, batch_size: int, device: torch.device,
                    with_confidence: bool = False, precision: Precision | None = None,
                    scales: Sequence[float] = (1.0,),
                    hflip: bool = False) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """Yield (argmax labels uint8, max softmax probability or None) for consecutive batches of frames.

    `precision` (g2a.device.resolve_precision) runs the forward pass under autocast; the softmax and argmax
    are taken in float32. `scales` other than (1.0,) or `hflip` average the softmax over those views of each
    frame (`augmented_probabilities`); the default is one plain forward pass.
    """
    precision = precision or Precision(None, device.type)
    augmented = tuple(scales) != (1.0,) or hflip
    for start in range(0, images_u8.shape[0], batch_size):
        batch = torch.from_numpy(np.ascontiguousarray(images_u8[start:start + batch_size]))
        x = normalize(to_float(to_device(batch, device)))
        if augmented:
            confidence, labels = augmented_probabilities(model, x, scales, hflip, precision).max(dim=1)
        else:
            with precision.autocast():
                logits = forward_padded(model, x)
            logits = logits.float()
            confidence, labels = logits.softmax(dim=1).max(dim=1) if with_confidence else (None, logits.argmax(dim=1))
        yield labels.to(torch.uint8).cpu().numpy(), (confidence.cpu().numpy() if with_confidence else None)
