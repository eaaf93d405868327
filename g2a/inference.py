"""Batched inference of a trained stage: rebuild its model from a checkpoint, predict frames."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from g2a.augment import normalize, to_float
from g2a.device import Precision
from g2a.models import build_model, forward_padded, load_checkpoint
from g2a.train.settings import model_settings


def checkpoint_config(provenance: dict[str, Any]) -> dict[str, Any]:
    """The config fragment a checkpoint was trained with."""
    return json.loads(provenance.get("config_json", "{}"))


def model_from_checkpoint(path: Path, device: torch.device) -> tuple[nn.Module, dict[str, Any]]:
    """The eval-mode model stored in a g2a checkpoint, and the checkpoint's provenance."""
    state, provenance = load_checkpoint(path)
    settings = model_settings(checkpoint_config(provenance).get("model"))
    # the stored weights replace any initial weights: build without reading weights files again
    model = build_model(int(provenance["num_classes"]), encoder=settings.encoder, encoder_weights=None,
                        output_stride=settings.output_stride, decoder_channels=settings.decoder_channels)
    model.load_state_dict(state)
    model = model.to(device).eval()
    return model, provenance


def _to_device(batch: torch.Tensor, device: torch.device) -> torch.Tensor:
    """uint8 frames to `device` (4x less to copy than float32; pinned and asynchronous on CUDA)."""
    if device.type != "cuda":
        return batch.to(device)
    return batch.pin_memory().to(device, non_blocking=True)


@torch.inference_mode()
def predict_batches(model: nn.Module, images_u8: np.ndarray, batch_size: int, device: torch.device,
                    with_confidence: bool = False,
                    precision: Precision | None = None) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """Yield (argmax labels uint8, max softmax probability or None) for consecutive batches of frames.

    `precision` (g2a.device.resolve_precision) runs the forward pass under autocast; the softmax and argmax
    are taken in float32.
    """
    precision = precision or Precision(None, device.type)
    for start in range(0, images_u8.shape[0], batch_size):
        batch = torch.from_numpy(np.ascontiguousarray(images_u8[start:start + batch_size]))
        with precision.autocast():
            logits = forward_padded(model, normalize(to_float(_to_device(batch, device))))
        logits = logits.float()
        if with_confidence:
            confidence, labels = logits.softmax(dim=1).max(dim=1)
            yield labels.to(torch.uint8).cpu().numpy(), confidence.cpu().numpy()
        else:
            yield logits.argmax(dim=1).to(torch.uint8).cpu().numpy(), None
