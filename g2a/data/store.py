"""HDF5 frame stores (docs/design.md, "Frame store"): atomic writing, checked reading.

A store holds `images` (N, H, W, 3) uint8, optionally `labels` (N, H, W) uint8, both chunked one frame per
chunk with gzip level 1, `frames` (N,) UTF-8 strings and the attributes listed in REQUIRED_ATTRS. It is
written to a temporary file and renamed, so a store under its final name is always complete.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from g2a.errors import DataError
from g2a.io import atomic_path, sha256_arrays

STORE_KIND = "frame_store"
REQUIRED_ATTRS = (
    "g2a_kind", "dataset", "list", "source_root", "source_csv", "resolution", "labelled", "num_classes",
    "ignore_index", "content_sha256", "source_sha256", "g2a_version",
)
COMPRESSION = "gzip"
COMPRESSION_LEVEL = 1
REBUILD_FIX = "delete it and rerun `g2a prepare` (or the workflow)"
_READ_ERRORS = (OSError, KeyError, ValueError, TypeError, RuntimeError)

Sample = tuple[np.ndarray, np.ndarray | None]


@dataclass
class FrameStore:
    """A frame store read into memory."""

    images: np.ndarray  # (N, H, W, 3) uint8
    labels: np.ndarray | None  # (N, H, W) uint8, or None for an unlabelled list
    frames: list[str]  # image paths as the CSV lists them
    attrs: dict[str, Any]

    def __len__(self) -> int:
        return len(self.frames)


class _StreamHash:
    """sha256_arrays computed block by block: header of each array, then its frames in order."""

    def __init__(self) -> None:
        self._digest = hashlib.sha256()

    def begin(self, dtype: np.dtype, shape: tuple[int, ...]) -> None:
        """Start an array: the same dtype/shape header that g2a.io.sha256_arrays writes."""
        self._digest.update(f"{np.dtype(dtype).str}{tuple(int(n) for n in shape)}".encode())

    def update(self, block: np.ndarray) -> None:
        self._digest.update(memoryview(np.ascontiguousarray(block)).cast("B"))

    def hexdigest(self) -> str:
        return self._digest.hexdigest()


def write_frame_store(
    path: str | Path,
    frames: Sequence[str],
    samples: Iterable[Sample],
    *,
    resolution: tuple[int, int],
    labelled: bool,
    attrs: Mapping[str, Any] | Callable[[], Mapping[str, Any]],
) -> Path:
    """Write one (image, label-or-None) sample per name in `frames`, atomically; returns the final path.

    `attrs` (or, if callable, what it returns once the last sample is consumed, for hashes computed while
    streaming) must give the REQUIRED_ATTRS except those the writer sets: g2a_kind, resolution, labelled,
    content_sha256 (sha256_arrays over images, then labels) and, if absent, g2a_version.

    As a label shard, the HDF5 file is built in memory (compressed, about the size of the file) and then
    written with plain file I/O: a full disk is then one ordinary error, not an HDF5 flush that fails again
    while the file is closed and at the interpreter's exit.
    """
    path = Path(path)
    count = len(frames)
    if count == 0:
        raise DataError("refusing to write an empty frame store (no frames)", path=path,
                        fix="list at least one frame")
    height, width = (int(v) for v in resolution)
    image = io.BytesIO()
    with h5py.File(image, "w") as handle:
        digest = _StreamHash()
        labels = _write_samples(handle, samples, count, (height, width), labelled, digest)
        if labels is not None:
            handle.create_dataset("labels", data=labels, chunks=(1, height, width),
                                  compression=COMPRESSION, compression_opts=COMPRESSION_LEVEL)
            digest.begin(labels.dtype, labels.shape)
            digest.update(labels)
        handle.create_dataset("frames", data=np.array(list(frames), dtype=object),
                              dtype=h5py.string_dtype("utf-8"))
        final = _final_attrs(attrs, (height, width), labelled)
        final["content_sha256"] = digest.hexdigest()
        _check_attrs_given(final, path)
        for key, value in final.items():
            handle.attrs[key] = _h5_value(value)
    with atomic_path(path) as tmp, open(tmp, "wb") as out:
        out.write(image.getbuffer())
    return path


def write_frame_store_arrays(
    path: str | Path, images: np.ndarray, labels: np.ndarray | None, frames: Sequence[str],
    attrs: Mapping[str, Any],
) -> Path:
    """write_frame_store for arrays already in memory."""
    samples = ((images[i], None if labels is None else labels[i]) for i in range(len(images)))
    return write_frame_store(path, frames, samples, resolution=images.shape[1:3], labelled=labels is not None,
                             attrs=attrs)


def _write_samples(
    handle: h5py.File, samples: Iterable[Sample], count: int, size_hw: tuple[int, int], labelled: bool,
    digest: _StreamHash,
) -> np.ndarray | None:
    """Stream images into the `images` dataset (and the hash); collect labels in memory; check the count."""
    height, width = size_hw
    images = handle.create_dataset("images", shape=(count, height, width, 3), dtype=np.uint8,
                                   chunks=(1, height, width, 3), compression=COMPRESSION,
                                   compression_opts=COMPRESSION_LEVEL)
    digest.begin(images.dtype, images.shape)
    labels = np.zeros((count, height, width), dtype=np.uint8) if labelled else None
    written = 0
    for image, label in samples:
        if written == count:
            raise ValueError(f"more samples than the {count} frame names")
        _check_sample(image, label, size_hw, labelled)
        images[written] = image
        digest.update(image)
        if labels is not None:
            labels[written] = label
        written += 1
    if written != count:
        raise ValueError(f"{written} samples for {count} frame names")
    return labels


def _check_sample(
    image: np.ndarray, label: np.ndarray | None, size_hw: tuple[int, int], labelled: bool
) -> None:
    """Shapes and dtypes of one sample (a caller bug, hence ValueError)."""
    height, width = size_hw
    if image.shape != (height, width, 3) or image.dtype != np.uint8:
        raise ValueError(f"image of shape {image.shape} {image.dtype}, expected ({height}, {width}, 3) uint8")
    if labelled and (label is None or label.shape != (height, width) or label.dtype != np.uint8):
        got = None if label is None else (label.shape, label.dtype)
        raise ValueError(f"label {got}, expected ({height}, {width}) uint8")


def _final_attrs(
    attrs: Mapping[str, Any] | Callable[[], Mapping[str, Any]], size_hw: tuple[int, int], labelled: bool
) -> dict[str, Any]:
    """The caller's attributes plus those the writer owns."""
    given = dict(attrs() if callable(attrs) else attrs)
    if "g2a_version" not in given:
        from g2a.provenance import code_version

        given["g2a_version"] = code_version()
    given.update(g2a_kind=STORE_KIND, resolution=tuple(size_hw), labelled=bool(labelled))
    return given


def _check_attrs_given(attrs: Mapping[str, Any], path: Path) -> None:
    missing = [key for key in REQUIRED_ATTRS if key not in attrs]
    if missing:
        raise ValueError(f"{path}: frame store attributes missing: {', '.join(missing)}")


def _h5_value(value: Any) -> Any:
    """An attribute value as HDF5 stores it (sequences become arrays)."""
    if isinstance(value, list | tuple):
        return np.asarray(value)
    if isinstance(value, Path):
        return str(value)
    return value


def plain_value(value: Any) -> Any:
    """An attribute value as plain Python (arrays become tuples, numpy scalars Python scalars)."""
    if isinstance(value, np.ndarray):
        return tuple(v.item() for v in value.ravel())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    return value


@contextlib.contextmanager
def open_frame_store(path: str | Path) -> Iterator[h5py.File]:
    """Open a store read-only after checking that it is a complete g2a frame store (for lazy access)."""
    path = Path(path)
    if path.is_dir():
        raise DataError("is a directory, not a frame store", path=path, fix="name the store's .h5 file in it")
    if not path.is_file():
        raise DataError("frame store not found", path=path, fix="run `g2a prepare` (or the workflow) first")
    try:
        handle = h5py.File(path, "r")
    except _READ_ERRORS as error:
        raise DataError(f"not a readable HDF5 file ({_short(error)})", path=path, fix=REBUILD_FIX) from None
    with handle:
        _check_structure(handle, path)
        yield handle


def store_attrs(path: str | Path) -> dict[str, Any]:
    """A store's attributes (checked, as plain Python values) without reading its frames."""
    with open_frame_store(path) as handle:
        return plain_attrs(handle)


def read_frame_store(path: str | Path, *, verify: bool = False) -> FrameStore:
    """Read a whole store into memory; `verify` recomputes content_sha256 and compares it."""
    path = Path(path)
    with open_frame_store(path) as handle:
        attrs = plain_attrs(handle)
        try:
            images = handle["images"][()]
            labels = handle["labels"][()] if attrs["labelled"] else None
            frames = [str(name) for name in handle["frames"].asstr()[()]]
        except _READ_ERRORS as error:
            raise DataError(f"corrupt frame store ({_short(error)})", path=path, fix=REBUILD_FIX) from None
    if verify:
        arrays = [images] if labels is None else [images, labels]
        if sha256_arrays(arrays) != attrs["content_sha256"]:
            raise DataError("frame store content does not match its content_sha256", path=path,
                            fix=REBUILD_FIX)
    return FrameStore(images=images, labels=labels, frames=frames, attrs=attrs)


def plain_attrs(handle: h5py.File | h5py.Dataset) -> dict[str, Any]:
    """The HDF5 attributes of a file or dataset as plain Python values."""
    return {key: plain_value(value) for key, value in handle.attrs.items()}


def _check_structure(handle: h5py.File, path: Path) -> None:
    """Raise DataError unless the file is a complete g2a frame store with consistent datasets."""
    try:
        kind = plain_value(handle.attrs.get("g2a_kind"))
        if kind != STORE_KIND:
            raise DataError(f"not a g2a frame store (g2a_kind={kind!r})", path=path, fix=REBUILD_FIX)
        missing = [key for key in REQUIRED_ATTRS if key not in handle.attrs]
        if missing:
            raise DataError(f"incomplete frame store (attributes missing: {', '.join(missing)})", path=path,
                            fix=REBUILD_FIX)
        problem = _shape_problem(handle)
    except _READ_ERRORS as error:
        raise DataError(f"corrupt frame store ({_short(error)})", path=path, fix=REBUILD_FIX) from None
    if problem:
        raise DataError(f"incomplete or inconsistent frame store ({problem})", path=path, fix=REBUILD_FIX)


def _shape_problem(handle: h5py.File) -> str | None:
    """What is wrong with the datasets' presence, shapes or dtypes, or None."""
    height, width = (int(v) for v in np.asarray(handle.attrs["resolution"]).ravel())
    labelled = bool(handle.attrs["labelled"])
    for name in ("images", "frames") + (("labels",) if labelled else ()):
        if not isinstance(handle.get(name), h5py.Dataset):
            return f"dataset {name!r} missing"
    if handle["frames"].ndim != 1:
        return f"frames has shape {handle['frames'].shape}, expected (N,)"
    count = handle["frames"].shape[0]
    expected = {"images": (count, height, width, 3)}
    if labelled:
        expected["labels"] = (count, height, width)
    for name, shape in expected.items():
        dataset = handle[name]
        if dataset.shape != shape or dataset.dtype != np.uint8:
            return f"{name} is {dataset.shape} {dataset.dtype}, expected {shape} uint8"
    if count <= 0:
        return "no frames"
    return None


def _short(error: BaseException) -> str:
    """An exception as one short line."""
    text = " ".join(str(error).split()) or type(error).__name__
    return text[:200]
