"""Losses: cross entropy that ignores the ignore index (unlike the public code, which averaged over it)."""

from __future__ import annotations

import torch
import torch.nn.functional as F


def cross_entropy(logits: torch.Tensor, target: torch.Tensor, ignore_index: int,
                  pixel_weight: torch.Tensor | None = None) -> torch.Tensor:
    """Mean CE over the non-ignored pixels (0 if there are none); optional per-pixel weights."""
    per_pixel = F.cross_entropy(logits.float(), target, ignore_index=ignore_index, reduction="none")
    valid = (target != ignore_index).to(per_pixel.dtype)
    if pixel_weight is not None:
        per_pixel = per_pixel * pixel_weight
    return per_pixel.sum() / valid.sum().clamp(min=1.0)
