"""`g2a prepare`: decode, validate and resize one CSV frame list into an HDF5 frame store."""

from __future__ import annotations

import hashlib
import logging
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from g2a.data.images import load_pair, same_proportions
from g2a.data.layouts import FrameRef, csv_path, listed_csv, read_frame_list
from g2a.data.spec import DatasetSpec, FrameList
from g2a.data.store import write_frame_store
from g2a.errors import DataError
from g2a.provenance import code_version, recorded_source_hash

log = logging.getLogger(__name__)


class SourceHash:
    """source_sha256: SHA-256 over the hex SHA-256 of the CSV's bytes, then of each listed file, in order."""

    def __init__(self) -> None:
        self._digest = hashlib.sha256()

    def add(self, data: bytes) -> None:
        self._digest.update(hashlib.sha256(data).hexdigest().encode())

    def hexdigest(self) -> str:
        return self._digest.hexdigest()


def prepare_list(spec: DatasetSpec, fl: FrameList, out_path: Path, progress: bool = True) -> Path:
    """Write the frame store of list `fl` to `out_path` (atomically); every frame is decoded once."""
    refs = read_frame_list(spec, fl)
    csv_file = csv_path(spec, fl)
    source = SourceHash()
    source.add(_read_bytes(csv_file))

    def attrs() -> dict[str, Any]:
        return {
            "dataset": spec.name,
            "list": fl.name,
            "source_root": str(spec.root),
            "source_csv": listed_csv(spec, fl),
            "num_classes": spec.num_classes,
            "ignore_index": spec.ignore_index,
            "source_sha256": source.hexdigest(),
            "g2a_version": code_version(),
            "code_sha256": recorded_source_hash("prepare"),
        }

    samples = _samples(spec, fl, refs, source, progress)
    return write_frame_store(Path(out_path), [ref.listed for ref in refs], samples,
                             resolution=spec.resolution, labelled=fl.labelled, attrs=attrs)


def _samples(
    spec: DatasetSpec, fl: FrameList, refs: list[FrameRef], source: SourceHash, progress: bool
) -> Iterator[tuple[np.ndarray, np.ndarray | None]]:
    """Decode each frame once (hashing its bytes on the way), with a progress bar on a terminal."""
    sizes: Counter[tuple[int, int]] = Counter()
    label_sizes: Counter[tuple[tuple[int, int], tuple[int, int]]] = Counter()  # (label, image) where they differ
    with tqdm(total=len(refs), desc=f"prepare {spec.name}/{fl.name}", unit="frame",
              disable=None if progress else True, leave=False) as bar:
        for ref in refs:
            image_data = _read_bytes(ref.image)
            source.add(image_data)
            label_data = None
            if ref.label is not None:
                label_data = _read_bytes(ref.label)
                source.add(label_data)
            try:
                frame = load_pair(ref.image, ref.label, spec.resolution, spec.num_classes, spec.ignore_index,
                                 image_data=image_data, label_data=label_data, palette=spec.palette)
            except DataError as error:
                raise DataError(f"{error.message} (row {ref.row} of {listed_csv(spec, fl)})", path=error.path,
                                fix=error.fix) from None
            sizes[frame.stored_hw] += 1
            if frame.label_stored_hw is not None and frame.label_stored_hw != frame.stored_hw:
                label_sizes[frame.label_stored_hw, frame.stored_hw] += 1
            yield frame.image, frame.label
            bar.update(1)
    warn_stretched(spec, fl, sizes)
    note_label_sizes(spec, fl, label_sizes, sum(sizes.values()))


def note_label_sizes(spec: DatasetSpec, fl: FrameList, label_sizes: Counter, frames: int) -> None:
    """Say in prepare's log where label maps are stored at another size than their images (scaled copies)."""
    if not label_sizes:
        return
    shown = ", ".join(f"{n} at {lw}x{lh} for {iw}x{ih} images"
                      for ((lh, lw), (ih, iw)), n in sorted(label_sizes.items(), key=lambda item: -item[1])[:3])
    log.warning("%s/%s: %d of %d label maps are stored at another size than their images (%s), scaled by one "
                "factor: each is resized to the resolution with nearest-neighbour", spec.name, fl.name,
                sum(label_sizes.values()), frames, shown)


def warn_stretched(spec: DatasetSpec, fl: FrameList, sizes: Counter[tuple[int, int]]) -> None:
    """Warn where frames of another aspect ratio than the configured resolution's are stretched to it."""
    stretched = {size: n for size, n in sizes.items() if not same_proportions(spec.resolution, size)}
    height, width = spec.resolution
    if not stretched:
        return
    shown = ", ".join(f"{n} at {w}x{h}" for (h, w), n in sorted(stretched.items(), key=lambda item: -item[1])[:3])
    log.warning("%s/%s: %d of %d frames (%s) have another aspect ratio than the resolution %dx%d (W x H) and are "
                "stretched to it; set datasets.%s.resolution ([H, W]) to their proportions to keep them",
                spec.name, fl.name, sum(stretched.values()), sum(sizes.values()), shown, width, height, spec.name)


def _read_bytes(path: Path) -> bytes:
    """A file's bytes, or a DataError naming it."""
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise DataError(f"cannot read the file ({error.strerror or error})", path=path,
                        fix="check that it exists and is readable") from None
