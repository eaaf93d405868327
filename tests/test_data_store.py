"""HDF5 frame stores: round trip, layout on disk, content hash, atomic writes, checked reads."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest

from g2a.data.store import (
    REQUIRED_ATTRS,
    read_frame_store,
    store_attrs,
    write_frame_store,
    write_frame_store_arrays,
)
from g2a.errors import DataError
from g2a.io import sha256_arrays

N, H, W = 5, 12, 20


def _arrays(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return (rng.integers(0, 256, size=(N, H, W, 3), dtype=np.uint8),
            rng.integers(0, 9, size=(N, H, W), dtype=np.uint8))


def _attrs(**extra: object) -> dict[str, object]:
    attrs = {"dataset": "fixture", "list": "car00", "source_root": "/data", "source_csv": "car00.csv",
             "num_classes": 9, "ignore_index": 9, "source_sha256": "ab" * 32, "g2a_version": "0.1.0+test"}
    attrs.update(extra)
    return attrs


def _names(count: int = N) -> list[str]:
    return [f"car00/images/{i:06d}.png" for i in range(count)]


def _message(call, *args) -> str:
    with pytest.raises(DataError) as info:
        call(*args)
    text = str(info.value)
    assert "\n" not in text and "delete it and rerun `g2a prepare`" in text
    return text


def test_round_trip(tmp_path: Path) -> None:
    images, labels = _arrays()
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    store = read_frame_store(path, verify=True)
    assert store.images.dtype == np.uint8 and store.images.shape == (N, H, W, 3)
    assert store.labels is not None and store.labels.dtype == np.uint8 and store.labels.shape == (N, H, W)
    assert np.array_equal(store.images, images) and np.array_equal(store.labels, labels)
    assert store.frames == _names() and len(store) == N
    attrs = store.attrs
    assert set(REQUIRED_ATTRS) <= set(attrs)
    assert attrs["g2a_kind"] == "frame_store" and attrs["resolution"] == (H, W)
    assert attrs["labelled"] is True and attrs["num_classes"] == 9 and attrs["g2a_version"] == "0.1.0+test"
    assert attrs["content_sha256"] == sha256_arrays([images, labels])
    assert store_attrs(path) == attrs


def test_layout_on_disk(tmp_path: Path) -> None:
    images, labels = _arrays()
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    with h5py.File(path, "r") as handle:
        assert handle["images"].chunks == (1, H, W, 3) and handle["labels"].chunks == (1, H, W)
        for name in ("images", "labels"):
            assert handle[name].compression == "gzip" and handle[name].compression_opts == 1
        assert h5py.check_string_dtype(handle["frames"].dtype).encoding == "utf-8"
        assert set(handle) == {"images", "labels", "frames"}


def test_unlabelled_store(tmp_path: Path) -> None:
    images, _ = _arrays()
    path = write_frame_store_arrays(tmp_path / "u.h5", images, None, _names(), _attrs())
    store = read_frame_store(path)
    assert store.labels is None and store.attrs["labelled"] is False
    assert store.attrs["content_sha256"] == sha256_arrays([images])
    with h5py.File(path, "r") as handle:
        assert "labels" not in handle


def test_content_hash_is_deterministic(tmp_path: Path) -> None:
    images, labels = _arrays()
    first = write_frame_store_arrays(tmp_path / "a.h5", images, labels, _names(), _attrs())
    second = write_frame_store_arrays(tmp_path / "b.h5", images, labels, _names(), _attrs(list="other"))
    assert store_attrs(first)["content_sha256"] == store_attrs(second)["content_sha256"]
    changed = labels.copy()
    changed[0, 0, 0] ^= 1
    third = write_frame_store_arrays(tmp_path / "c.h5", images, changed, _names(), _attrs())
    assert store_attrs(third)["content_sha256"] != store_attrs(first)["content_sha256"]


def test_non_ascii_frame_names(tmp_path: Path) -> None:
    images, labels = _arrays()
    names = [f"strasse_ü/{i}.png" for i in range(N)]
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, names, _attrs())
    assert read_frame_store(path).frames == names


def _failing(images: np.ndarray, labels: np.ndarray, after: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    for i in range(after):
        yield images[i], labels[i]
    raise DataError("frame 3 is broken", path="x.png")


def test_failed_write_leaves_nothing_under_the_final_name(tmp_path: Path) -> None:
    images, labels = _arrays()
    final = tmp_path / "stores" / "s.h5"
    with pytest.raises(DataError, match="frame 3 is broken"):
        write_frame_store(final, _names(), _failing(images, labels, 2), resolution=(H, W), labelled=True,
                          attrs=_attrs())
    assert not final.parent.exists(), "the store is built in memory: a failed one writes nothing, no temp file"


def test_failed_rewrite_keeps_the_older_store(tmp_path: Path) -> None:
    images, labels = _arrays()
    final = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    before = final.read_bytes()
    new_images, new_labels = _arrays(seed=1)
    with pytest.raises(DataError):
        write_frame_store(final, _names(), _failing(new_images, new_labels, 2), resolution=(H, W),
                          labelled=True, attrs=_attrs())
    assert final.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["s.h5"]
    assert np.array_equal(read_frame_store(final).images, images)


def test_too_few_samples_and_missing_attrs_are_refused(tmp_path: Path) -> None:
    images, labels = _arrays()
    with pytest.raises(ValueError, match="4 samples for 5"):
        write_frame_store(tmp_path / "s.h5", _names(), zip(images[:4], labels[:4], strict=True),
                          resolution=(H, W), labelled=True, attrs=_attrs())
    attrs = _attrs()
    del attrs["source_sha256"]
    with pytest.raises(ValueError, match="source_sha256"):
        write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), attrs)
    assert not (tmp_path / "s.h5").exists()
    with pytest.raises(DataError, match="empty"):
        write_frame_store(tmp_path / "s.h5", [], iter([]), resolution=(H, W), labelled=True, attrs=_attrs())


def test_callable_attrs_are_read_after_the_last_sample(tmp_path: Path) -> None:
    images, labels = _arrays()
    seen: list[int] = []

    def samples() -> Iterator[tuple[np.ndarray, np.ndarray]]:
        for i in range(N):
            seen.append(i)
            yield images[i], labels[i]

    path = write_frame_store(tmp_path / "s.h5", _names(), samples(), resolution=(H, W), labelled=True,
                             attrs=lambda: _attrs(source_sha256=f"seen {len(seen)}"))
    assert store_attrs(path)["source_sha256"] == "seen 5"


def test_reading_a_missing_store(tmp_path: Path) -> None:
    with pytest.raises(DataError, match="frame store not found"):
        read_frame_store(tmp_path / "nope.h5")


def test_reading_a_non_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "s.h5"
    path.write_bytes(b"not hdf5 at all")
    assert _message(read_frame_store, path).startswith(f"{path}: not a readable HDF5 file")


def test_reading_a_foreign_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "s.h5"
    with h5py.File(path, "w") as handle:
        handle["images"] = np.zeros((1, H, W, 3), np.uint8)
    assert "not a g2a frame store" in _message(store_attrs, path)


def test_reading_a_store_missing_attributes_or_datasets(tmp_path: Path) -> None:
    images, labels = _arrays()
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    with h5py.File(path, "a") as handle:
        del handle.attrs["content_sha256"]
    assert "incomplete frame store (attributes missing: content_sha256)" in _message(read_frame_store, path)
    path = write_frame_store_arrays(tmp_path / "t.h5", images, labels, _names(), _attrs())
    with h5py.File(path, "a") as handle:
        del handle["labels"]
    assert "dataset 'labels' missing" in _message(read_frame_store, path)
    path = write_frame_store_arrays(tmp_path / "v.h5", images, labels, _names(), _attrs())
    with h5py.File(path, "a") as handle:
        handle.attrs["resolution"] = np.array([H + 1, W])
    assert "inconsistent" in _message(read_frame_store, path)


def test_reading_a_truncated_store(tmp_path: Path) -> None:
    images, labels = _arrays()
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    assert str(path) in _message(read_frame_store, path)


def test_verify_detects_changed_content(tmp_path: Path) -> None:
    images, labels = _arrays()
    path = write_frame_store_arrays(tmp_path / "s.h5", images, labels, _names(), _attrs())
    with h5py.File(path, "a") as handle:
        handle["labels"][0, 0, 0] = (int(labels[0, 0, 0]) + 1) % 9
    read_frame_store(path)  # the structure is fine
    assert "does not match its content_sha256" in _message(lambda p: read_frame_store(p, verify=True), path)


def test_outputs_are_readable_by_others_as_the_umask_allows(tmp_path: Path) -> None:
    """atomic_path's temporary file is private (mkstemp's 0600); the renamed output has a plain open()'s mode."""
    import os

    from g2a.io import atomic_path

    before = os.umask(0o027)
    try:
        with atomic_path(tmp_path / "group.txt") as tmp:
            tmp.write_text("x")
        os.umask(0o022)
        with atomic_path(tmp_path / "world.txt") as tmp:
            tmp.write_text("x")
    finally:
        os.umask(before)
    assert (tmp_path / "group.txt").stat().st_mode & 0o777 == 0o640
    assert (tmp_path / "world.txt").stat().st_mode & 0o777 == 0o644
