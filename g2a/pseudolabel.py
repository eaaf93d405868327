"""Nearest-neighbour pseudo-labelling: N_{i-1} labels the unlabelled frames U_i (hard argmax)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from g2a.data.shard import write_label_shard
from g2a.data.store import read_frame_store
from g2a.device import resolve_precision
from g2a.errors import ConfigError
from g2a.inference import model_from_checkpoint, predict_batches
from g2a.io import sha256_file
from g2a.models import check_compatible
from g2a.provenance import provenance_attrs


def pseudolabel(checkpoint: Path, store: Path, out: Path, *, height: float, device: torch.device,
                batch_size: int = 32, confidence: float | None = None, amp: str | None = None,
                scales: Sequence[float] = (1.0,), hflip: bool = False, progress: bool = True) -> Path:
    """Label every frame of `store` with the model of `checkpoint`; write the shard `out` atomically.

    With `confidence`, pixels whose top softmax probability is below it become the ignore index
    (an option beyond the paper, which uses hard labels everywhere). `amp` (bf16 / fp16) runs the network
    under autocast on CUDA (ignored on the CPU). `scales` and `hflip` label each frame with the softmax averaged
    over those rescaled and mirrored views (test-time augmentation, beyond the paper; off by default).
    """
    scales = tuple(float(scale) for scale in scales)
    if not scales or min(scales) <= 0:
        raise ConfigError(f"pseudolabel.scales must be positive factors, got {list(scales)}",
                          fix="give factors above 0, e.g. [1.0] (off) or [1.0, 1.25, 1.5]")
    precision = resolve_precision(amp, device, key="pseudolabel.amp")
    frames = read_frame_store(store)
    model, producer = model_from_checkpoint(checkpoint, device)
    num_classes, ignore_index = int(frames.attrs["num_classes"]), int(frames.attrs["ignore_index"])
    check_compatible(producer, num_classes=num_classes, dataset=str(frames.attrs["dataset"]), path=checkpoint)
    labels = np.empty(frames.images.shape[:3], dtype=np.uint8)
    bar = tqdm(total=len(labels), desc=f"pseudo-label {out.stem}", unit="frame", disable=not progress)
    start = 0
    for predicted, top in predict_batches(model, frames.images, batch_size, device,
                                          with_confidence=confidence is not None, precision=precision,
                                          scales=scales, hflip=hflip):
        if top is not None and confidence is not None:
            predicted[top < confidence] = ignore_index
        labels[start:start + len(predicted)] = predicted
        start += len(predicted)
        bar.update(len(predicted))
    bar.close()
    producer_sha, store_sha = sha256_file(checkpoint), str(frames.attrs["content_sha256"])
    inputs = {str(checkpoint): producer_sha, str(store): store_sha}
    options = {"confidence": confidence, "scales": list(scales), "hflip": hflip, "precision": precision.label}
    attrs = provenance_attrs(kind="label_shard", config=options, inputs=inputs)
    attrs.update({
        "producer_checkpoint_sha256": producer_sha,
        "frame_store_sha256": store_sha,
        "frame_store": str(store),
        "height": float(height),
        "dataset": str(frames.attrs["dataset"]),
        "num_classes": num_classes,
        "ignore_index": ignore_index,
    })
    return write_label_shard(out, labels, attrs)
