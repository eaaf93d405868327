"""HDF5 label shards: the pseudo-labels X_i = N(U_i) of one height, with their producer recorded."""

from __future__ import annotations

import io
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from g2a.data.store import plain_attrs
from g2a.errors import DataError, StaleInputError
from g2a.io import atomic_path, sha256_arrays

SHARD_KIND = "label_shard"


@dataclass
class LabelShard:
    """Pseudo-labels of the frames of one frame store, in the store's order."""

    labels: np.ndarray  # (N, H, W) uint8
    attrs: dict[str, Any]


def write_label_shard(path: Path, labels: np.ndarray, attrs: dict[str, Any]) -> Path:
    """Write a shard atomically: (N, H, W) uint8, one gzip-1 chunk per frame, provenance attributes.

    The HDF5 file is built in memory and then written with plain file I/O: a full disk is then an ordinary
    OSError (HDF5 left with a failed flush crashes the interpreter at exit), and the labels are in memory anyway.
    """
    labels = np.ascontiguousarray(labels, dtype=np.uint8)
    image = io.BytesIO()
    with h5py.File(image, "w") as handle:
        handle.create_dataset("labels", data=labels, chunks=(1, *labels.shape[1:]),
                              compression="gzip", compression_opts=1)
        for key, value in attrs.items():
            handle.attrs[key] = value if isinstance(value, str | int | float) else json.dumps(value)
        handle.attrs["g2a_kind"] = SHARD_KIND
        handle.attrs["content_sha256"] = sha256_arrays([labels])
    with atomic_path(path) as tmp, open(tmp, "wb") as out:
        out.write(image.getbuffer())
    return path


def read_label_shard(path: Path) -> LabelShard:
    """Read a shard, refusing files that are not complete g2a label shards."""
    if not Path(path).is_file():
        raise DataError("label shard not found", path=path,
                        fix="make it with `g2a pseudolabel` (the workflow's pseudolabel_<i> job writes it), or "
                            "correct the path")
    try:
        with h5py.File(path, "r") as handle:
            attrs = plain_attrs(handle)
            if attrs.get("g2a_kind") != SHARD_KIND or "labels" not in handle:
                raise DataError("not a g2a label shard", path=path, fix="delete it and rerun the workflow")
            labels = handle["labels"][...]
    except OSError as error:
        raise DataError(f"unreadable label shard ({error})", path=path,
                        fix="delete it and rerun the workflow") from None
    return LabelShard(labels, attrs)


def check_shard_matches(shard: LabelShard, path: Path, store_attrs: dict[str, Any]) -> None:
    """Refuse a shard that labels frames other than those of the given frame store."""
    expected = store_attrs.get("content_sha256")
    if shard.attrs.get("frame_store_sha256") != expected:
        raise StaleInputError(
            f"label shard was made from frame store {str(shard.attrs.get('frame_store_sha256'))[:12]}…, "
            f"but the current store is {str(expected)[:12]}…",
            path=path, fix="delete the shard (or run the workflow, which rebuilds it)",
        )
