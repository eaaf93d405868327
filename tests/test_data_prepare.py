"""`prepare_list`: CSV list -> validated, resized HDF5 frame store, for both layouts."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fixtures import write_png
from PIL import Image

from g2a.data.layouts import read_frame_list
from g2a.data.prepare import prepare_list
from g2a.data.spec import DatasetSpec
from g2a.data.store import read_frame_store, store_attrs
from g2a.errors import DataError
from g2a.io import sha256_arrays
from g2a.provenance import code_version, source_hash


def _fails(spec: DatasetSpec, name: str, out: Path) -> str:
    with pytest.raises(DataError) as info:
        prepare_list(spec, spec.frame_list(name), out, progress=False)
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    text = str(info.value)
    assert "\n" not in text and "Fix:" in text
    return text


def test_airsim_list(airsim_spec: DatasetSpec, airsim_root: Path, tmp_path: Path) -> None:
    fl = airsim_spec.ground.train
    out = prepare_list(airsim_spec, fl, tmp_path / "frames" / "car00.h5", progress=False)
    store = read_frame_store(out, verify=True)
    assert store.images.shape == (4, 12, 20, 3)
    assert store.labels is not None and store.labels.shape == (4, 12, 20)
    refs = read_frame_list(airsim_spec, fl)
    assert store.frames == [ref.listed for ref in refs]
    # the stored 40x24 frame, resized here by PIL itself: bilinear for the image, nearest for the label
    with Image.open(refs[1].image) as image, Image.open(refs[1].label) as label:
        assert np.array_equal(store.images[1], np.asarray(image.convert("RGB").resize((20, 12), Image.BILINEAR)))
        assert np.array_equal(store.labels[1], np.asarray(label.resize((20, 12), Image.NEAREST)))
    attrs = store.attrs
    assert attrs["dataset"] == "fixture" and attrs["list"] == "car00" and attrs["source_csv"] == "car00.csv"
    assert attrs["source_root"] == str(airsim_root) and attrs["resolution"] == (12, 20)
    assert attrs["num_classes"] == 9 and attrs["ignore_index"] == 9 and attrs["labelled"] is True
    assert attrs["g2a_version"] == code_version() and attrs["code_sha256"] == source_hash("prepare")
    assert attrs["content_sha256"] == sha256_arrays([store.images, store.labels])
    assert set(np.unique(store.labels)) <= set(range(9)) | {9}


def test_airsim_test_list(airsim_spec: DatasetSpec, tmp_path: Path) -> None:
    assert airsim_spec.test is not None
    store = read_frame_store(prepare_list(airsim_spec, airsim_spec.test, tmp_path / "t.h5", progress=False))
    assert store.frames[0] == "images/000000.png" and store.attrs["source_csv"] == "test/uav_test2.csv"


def test_airs_lists(airs_spec: DatasetSpec, tmp_path: Path) -> None:
    ground = read_frame_store(prepare_list(airs_spec, airs_spec.ground.train, tmp_path / "g.h5",
                                           progress=False))
    assert ground.images.shape[0] == 3 and ground.labels is not None
    assert ground.attrs["num_classes"] == 13 and ground.attrs["ignore_index"] == 255
    assert 255 in np.unique(ground.labels)
    flight = airs_spec.flight[0]
    unlabelled = read_frame_store(prepare_list(airs_spec, flight.train, tmp_path / "u.h5", progress=False))
    assert unlabelled.labels is None and unlabelled.attrs["labelled"] is False and len(unlabelled) == 4
    assert flight.eval is not None
    evaluation = read_frame_store(prepare_list(airs_spec, flight.eval, tmp_path / "e.h5", progress=False))
    assert evaluation.labels is not None and len(evaluation) == 2


def test_hashes_are_deterministic_and_track_the_source(airsim_spec: DatasetSpec, airsim_root: Path,
                                                       tmp_path: Path) -> None:
    fl = airsim_spec.ground.train
    first = store_attrs(prepare_list(airsim_spec, fl, tmp_path / "a.h5", progress=False))
    second = store_attrs(prepare_list(airsim_spec, fl, tmp_path / "b.h5"))
    assert first["content_sha256"] == second["content_sha256"]
    assert first["source_sha256"] == second["source_sha256"]
    image = airsim_root / "car00/images/000003.png"
    Image.open(image).save(image, format="PNG", compress_level=1)  # same pixels, other bytes
    third = store_attrs(prepare_list(airsim_spec, fl, tmp_path / "c.h5", progress=False))
    assert third["content_sha256"] == first["content_sha256"]
    assert third["source_sha256"] != first["source_sha256"]


def test_bad_frame_mid_list_leaves_no_store(airsim_spec: DatasetSpec, airsim_root: Path,
                                            tmp_path: Path) -> None:
    label = airsim_root / "uav02/semantic/000002.png"
    values = np.asarray(Image.open(label)).copy()
    values[0, 0] = 42
    write_png(label, values)
    text = _fails(airsim_spec, "uav02", tmp_path / "uav02.h5")
    assert text.startswith(f"{label}: label values 42 are neither class ids 0..8 nor the ignore index 9")
    assert "(row 3 of uav02.csv)" in text


def test_truncated_image_is_reported_with_its_row(airsim_spec: DatasetSpec, airsim_root: Path,
                                                  tmp_path: Path) -> None:
    image = airsim_root / "car00/images/000001.png"
    image.write_bytes(image.read_bytes()[:-40])
    text = _fails(airsim_spec, "car00", tmp_path / "car00.h5")
    assert text.startswith(f"{image}: cannot decode the image") and "(row 2 of car00.csv)" in text


def test_grayscale_image_is_rejected(airsim_spec: DatasetSpec, airsim_root: Path, tmp_path: Path) -> None:
    image = airsim_root / "car00/images/000000.png"
    Image.open(image).convert("L").save(image)
    assert "expected an RGB image, got mode 'L'" in _fails(airsim_spec, "car00", tmp_path / "car00.h5")


def test_size_mismatch(airsim_spec: DatasetSpec, airsim_root: Path, tmp_path: Path) -> None:
    label = airsim_root / "uav03/semantic/000000.png"
    write_png(label, np.zeros((24, 41), np.uint8))
    text = _fails(airsim_spec, "uav03", tmp_path / "uav03.h5")
    assert text.startswith(f"{label}: label is 41x24 px but its image") and "(row 1 of uav03.csv)" in text


@pytest.mark.parametrize("step", [2, 4])
def test_a_label_map_of_the_images_proportions_at_another_size_is_resized(airsim_spec: DatasetSpec,
                                                                         airsim_root: Path, tmp_path: Path,
                                                                         caplog: pytest.LogCaptureFixture,
                                                                         step: int) -> None:
    """A 20x12 (or 10x6) label map of a 40x24 image (as AirSim-Drone's labels may be stored at the training size):
    nearest-resized to the 20x12 resolution like any other, and counted in prepare's log; other proportions stay
    an error (test_size_mismatch)."""
    label = airsim_root / "uav03/semantic/000000.png"
    full = np.asarray(Image.open(label))
    small = full[::step, ::step].copy()  # the image's proportions, at the resolution (step 2) or half of it (4)
    write_png(label, small)
    store = read_frame_store(prepare_list(airsim_spec, airsim_spec.frame_list("uav03"), tmp_path / "uav03.h5",
                                          progress=False))
    twice = step // 2  # how many times each stored pixel is repeated, per axis, at the resolution
    np.testing.assert_array_equal(store.labels[0], np.repeat(np.repeat(small, twice, 0), twice, 1))
    stored = f"{small.shape[1]}x{small.shape[0]}"
    assert f"fixture/uav03: 1 of 4 label maps are stored at another size than their images (1 at {stored} for " \
           "40x24" in caplog.text


def test_frames_of_another_aspect_ratio_are_named_when_stretched(airsim_spec: DatasetSpec, airsim_root: Path,
                                                                 tmp_path: Path,
                                                                 caplog: pytest.LogCaptureFixture) -> None:
    """The resolution stretches every frame to it: a 4:3 frame among 5:3 ones is stored, with a warning."""
    prepare_list(airsim_spec, airsim_spec.ground.train, tmp_path / "as_configured.h5", progress=False)
    assert "aspect ratio" not in caplog.text  # 24 x 40 frames at a 12 x 20 resolution keep their proportions
    rng = np.random.default_rng(0)
    write_png(airsim_root / "car00/images/000001.png", rng.integers(0, 256, (30, 40, 3), dtype=np.uint8))
    write_png(airsim_root / "car00/semantic/000001.png", np.zeros((30, 40), np.uint8))
    store = read_frame_store(prepare_list(airsim_spec, airsim_spec.ground.train, tmp_path / "car00.h5",
                                          progress=False))
    assert store.images.shape[1:3] == (12, 20)
    assert "fixture/car00: 1 of 4 frames (1 at 40x30) have another aspect ratio than the resolution 20x12" in \
        caplog.text and "datasets.fixture.resolution" in caplog.text


def test_empty_list(airs_spec: DatasetSpec, airs_root: Path, tmp_path: Path) -> None:
    (airs_root / "uav03.csv").write_text("")
    text = _fails(airs_spec, "uav03", tmp_path / "uav03.h5")
    assert text.startswith(f"{airs_root / 'uav03.csv'}: frame list 'uav03' is empty")


def test_failure_keeps_an_older_store(airsim_spec: DatasetSpec, airsim_root: Path, tmp_path: Path) -> None:
    out = prepare_list(airsim_spec, airsim_spec.ground.train, tmp_path / "frames/car00.h5", progress=False)
    before = out.read_bytes()
    (airsim_root / "car00/images/000003.png").write_bytes(b"broken")
    with pytest.raises(DataError):
        prepare_list(airsim_spec, airsim_spec.ground.train, out, progress=False)
    assert out.read_bytes() == before and [p.name for p in out.parent.iterdir()] == ["car00.h5"]
