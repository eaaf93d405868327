"""Assemble a stage's training data from frame stores and label shards, recording their hashes."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from g2a.data.shard import LabelShard, check_shard_matches, read_label_shard
from g2a.data.store import read_frame_store
from g2a.errors import DataError, G2AError, StaleInputError
from g2a.io import sha256_file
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
        store, sep, shard = text.partition("=")
        if not store or (sep and not shard):  # 'STORE=' would train on the store's own (true) labels
            raise G2AError(f"--labelled {text!r} names no {'frame store' if not store else 'label shard'}",
                           fix="give STORE (its own labels) or STORE=SHARD (the shard's pseudo-labels)")
        return cls(Path(store), Path(shard) if shard else None)


@dataclass
class AssembledData:
    data: StageData
    inputs: dict[str, str] = field(default_factory=dict)  # input path -> content hash
    dataset: str = ""


def parse_producers(texts: list[str]) -> dict[Path, Path]:
    """'SHARD=CHECKPOINT' pairs: the checkpoint that must have made each label shard."""
    producers = {}
    for text in texts:
        shard, _, checkpoint = text.partition("=")
        if not shard or not checkpoint:
            raise G2AError(f"--producer {text!r} is not SHARD=CHECKPOINT", fix="give the shard and its checkpoint")
        producers[Path(shard)] = Path(checkpoint)
    return producers


def check_producer(shard: LabelShard, path: Path, checkpoint: Path) -> None:
    """Refuse a shard that records another producer than `checkpoint` (a stale or foreign shard)."""
    if not checkpoint.is_file():
        raise G2AError("checkpoint not found", path=checkpoint, fix=f"run the stage that makes it before {path.name}")
    recorded, actual = str(shard.attrs.get("producer_checkpoint_sha256")), sha256_file(checkpoint)
    if recorded != actual:
        raise StaleInputError(
            f"label shard was made by checkpoint {recorded[:12]}…, not by {checkpoint} ({actual[:12]}…): "
            "it is stale or from another chain",
            path=path, fix=f"delete {path} and rerun the workflow (or `snakemake --forcerun` the pseudolabel job "
                           f"that writes {path.name})",
        )


def _labelled(source: LabelledSource, inputs: dict[str, str],
              producers: Mapping[Path, Path]) -> tuple[np.ndarray, np.ndarray, dict]:
    frames = read_frame_store(source.store)
    inputs[str(source.store)] = str(frames.attrs["content_sha256"])
    if source.shard is None:
        if frames.labels is None:
            raise DataError("frame store has no labels to train on", path=source.store,
                            fix="give a label shard (STORE=SHARD) for unlabelled frames")
        return frames.images, frames.labels, frames.attrs
    shard = read_label_shard(source.shard)
    check_shard_matches(shard, source.shard, frames.attrs)
    if source.shard in producers:
        check_producer(shard, source.shard, producers[source.shard])
    inputs[str(source.shard)] = str(shard.attrs["content_sha256"])
    return frames.images, shard.labels, frames.attrs


def assemble(labelled: list[LabelledSource], unlabelled: list[Path],
             producers: Mapping[Path, Path] | None = None) -> AssembledData:
    """Ψ (labelled pool) and U (unlabelled pool) of one stage, checking that every input agrees.

    `producers` maps label shards to the checkpoints that must have made them (checked by hash).
    """
    if not labelled:
        raise G2AError("a stage needs at least one labelled source", fix="pass --labelled STORE[=SHARD]")
    producers = dict(producers or {})
    unknown = sorted(str(shard) for shard in set(producers) - {source.shard for source in labelled})
    if unknown:
        raise G2AError(f"--producer names shard(s) that no --labelled source uses: {', '.join(unknown)}",
                       fix="pair each --producer SHARD with a --labelled STORE=SHARD")
    inputs: dict[str, str] = {}
    parts, metas = [], []
    for source in labelled:
        images, labels, attrs = _labelled(source, inputs, producers)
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
