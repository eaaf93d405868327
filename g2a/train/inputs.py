"""Assemble a stage's training data from frame stores and label shards, recording their hashes."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from g2a.data.shard import check_shard_matches, read_label_shard
from g2a.data.store import read_frame_store
from g2a.errors import DataError, G2AError
from g2a.train.pools import LabelledPool, UnlabelledPool
from g2a.train.stage import StageData


@dataclass(frozen=True)
class LabelledSource:
    """Frames of one frame store with labels: the store's own (ground truth) or a shard's (pseudo-labels)."""

    store: Path
    shard: Path | None = None

    @classmethod
    def parse(cls, text: str) -> LabelledSource:
        """'STORE' (ground truth) or 'STORE=SHARD' (pseudo-labels)."""
        store, _, shard = text.partition("=")
        return cls(Path(store), Path(shard) if shard else None)


@dataclass
class AssembledData:
    data: StageData
    inputs: dict[str, str] = field(default_factory=dict)  # input path -> content hash
    dataset: str = ""


def _labelled(source: LabelledSource, inputs: dict[str, str]) -> tuple[np.ndarray, np.ndarray, dict]:
    frames = read_frame_store(source.store)
    inputs[str(source.store)] = str(frames.attrs["content_sha256"])
    if source.shard is None:
        if frames.labels is None:
            raise DataError("frame store has no labels to train on", path=source.store,
                            fix="give a label shard (STORE=SHARD) for unlabelled frames")
        return frames.images, frames.labels, frames.attrs
    shard = read_label_shard(source.shard)
    check_shard_matches(shard, source.shard, frames.attrs)
    inputs[str(source.shard)] = str(shard.attrs["content_sha256"])
    return frames.images, shard.labels, frames.attrs


def assemble(labelled: list[LabelledSource], unlabelled: list[Path]) -> AssembledData:
    """Ψ (labelled pool) and U (unlabelled pool) of one stage, checking that every input agrees."""
    if not labelled:
        raise G2AError("a stage needs at least one labelled source", fix="pass --labelled STORE[=SHARD]")
    inputs: dict[str, str] = {}
    parts, metas = [], []
    for source in labelled:
        images, labels, attrs = _labelled(source, inputs)
        parts.append((images, labels))
        metas.append((source.store, attrs))
    unlabelled_parts = []
    for store in unlabelled:
        frames = read_frame_store(store)
        inputs[str(store)] = str(frames.attrs["content_sha256"])
        unlabelled_parts.append(frames.images)
        metas.append((store, frames.attrs))
    _check_consistent(metas)
    first = metas[0][1]
    data = StageData(
        labelled=LabelledPool.concat(parts),
        unlabelled=UnlabelledPool.concat(unlabelled_parts) if unlabelled_parts else None,
        num_classes=int(first["num_classes"]),
        ignore_index=int(first["ignore_index"]),
    )
    return AssembledData(data, inputs, str(first["dataset"]))


def _check_consistent(metas: list[tuple[Path, dict]]) -> None:
    """All stores of a stage must come from one data set at one resolution."""
    reference_path, reference = metas[0]
    for path, attrs in metas[1:]:
        for key in ("dataset", "num_classes", "ignore_index"):
            if str(attrs.get(key)) != str(reference.get(key)):
                raise DataError(
                    f"frame store has {key}={attrs.get(key)} but {reference_path.name} has {reference.get(key)}",
                    path=path, fix="train a stage on stores of one data set (rerun g2a prepare)",
                )
        if list(np.asarray(attrs.get("resolution"))) != list(np.asarray(reference.get("resolution"))):
            raise DataError(f"frame store resolution differs from {reference_path.name}", path=path,
                            fix="prepare every store of the data set at one resolution")
