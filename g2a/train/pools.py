"""In-memory pools of training frames and the epoch-wise sampler that draws batches from them."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class LabelledPool:
    """Ψ_i: frames with (pseudo-)labels, concatenated over heights; sampled uniformly over the union."""

    images: torch.Tensor  # (N, H, W, 3) uint8
    labels: torch.Tensor  # (N, H, W) uint8

    @classmethod
    def concat(cls, parts: Sequence[tuple[np.ndarray, np.ndarray]]) -> LabelledPool:
        """Join (images, labels) arrays of several heights (all at the same resolution)."""
        _check_same_size([images for images, _ in parts])
        for images, labels in parts:
            if images.shape[:3] != labels.shape:
                raise ValueError(f"images {images.shape} and labels {labels.shape} do not align")
        images = torch.from_numpy(np.concatenate([p[0] for p in parts]))
        labels = torch.from_numpy(np.concatenate([p[1] for p in parts]))
        return cls(images, labels)

    def __len__(self) -> int:
        return self.images.shape[0]


@dataclass
class UnlabelledPool:
    """U_i: frames without labels (the unlabelled flight frames of one or more heights)."""

    images: torch.Tensor  # (N, H, W, 3) uint8

    @classmethod
    def concat(cls, parts: Sequence[np.ndarray]) -> UnlabelledPool:
        _check_same_size(parts)
        return cls(torch.from_numpy(np.concatenate(list(parts))))

    def __len__(self) -> int:
        return self.images.shape[0]


def _check_same_size(arrays: Sequence[np.ndarray]) -> None:
    if not arrays:
        raise ValueError("a training pool needs at least one set of frames")
    sizes = {a.shape[1:3] for a in arrays}
    if len(sizes) != 1:
        raise ValueError(f"frames of one pool differ in size: {sorted(sizes)}")


class EpochSampler:
    """Draws batches of indices without replacement within an epoch (a fresh permutation per epoch)."""

    def __init__(self, size: int, generator: torch.Generator) -> None:
        self.size = size
        self.generator = generator
        self.order = torch.randperm(size, generator=generator)
        self.position = 0

    def next(self, batch: int) -> torch.Tensor:
        """The next `batch` indices (wrapping into a new epoch as needed)."""
        picked = []
        while batch > 0:
            if self.position == self.size:
                self.order = torch.randperm(self.size, generator=self.generator)
                self.position = 0
            take = min(batch, self.size - self.position)
            picked.append(self.order[self.position:self.position + take])
            self.position += take
            batch -= take
        return torch.cat(picked)

    def state_dict(self) -> dict[str, object]:
        return {"order": self.order.clone(), "position": self.position, "size": self.size}

    def load_state_dict(self, state: dict[str, object]) -> None:
        if state["size"] != self.size:
            raise ValueError("sampler state belongs to a pool of another size")
        self.order = state["order"].clone()  # type: ignore[union-attr]
        self.position = int(state["position"])  # type: ignore[arg-type]
