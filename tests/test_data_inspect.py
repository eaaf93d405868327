"""`inspect_dataset` / `format_report` over the raw fixtures, and label colourising."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from fixtures import AIRSIM_PALETTE
from PIL import Image

from g2a.data.inspect import default_font, format_report, inspect_dataset, montage_layout
from g2a.data.palette import colorize
from g2a.data.shares import pixel_shares
from g2a.data.spec import DatasetSpec
from g2a.errors import DataError


def test_colorize() -> None:
    label = np.array([[0, 3], [9, 8]], dtype=np.uint8)
    colours = colorize(label, AIRSIM_PALETTE, ignore_index=9)
    assert colours.shape == (2, 2, 3) and colours.dtype == np.uint8
    assert tuple(colours[0, 0]) == (0, 255, 0) and tuple(colours[0, 1]) == (0, 0, 255)
    assert tuple(colours[1, 0]) == (0, 0, 0) and tuple(colours[1, 1]) == (0, 255, 255)
    batch = colorize(np.stack([label, label]).astype(np.int64), AIRSIM_PALETTE, 9)
    assert batch.shape == (2, 2, 2, 3)


def _shares_sum_to_one(entry: dict) -> None:
    assert math.isclose(sum(entry["class_shares"].values()), 1.0, rel_tol=1e-9)
    assert 0.0 < entry["ignored_share"] < 0.2


def test_airsim_report_and_montage(airsim_spec: DatasetSpec, tmp_path: Path) -> None:
    montage = tmp_path / "inspect" / "montage.png"
    report = inspect_dataset(airsim_spec, montage)
    assert report["lists"]["car00"]["frames"] == 4 and report["lists"]["uav_test2"]["frames"] == 4
    assert [h["height"] for h in report["heights"]] == [1.0, 2.0, 3.0]
    assert [h["share_lists"] for h in report["heights"]] == [["car00"], ["uav02"], ["uav03"]]
    for entry in [*report["heights"], report["test"], report["overall"]]:
        _shares_sum_to_one(entry)
    pixels = 12 * 20 * 4
    assert report["heights"][0]["labelled_pixels"] + report["heights"][0]["ignored_pixels"] == pixels
    assert report["overall"]["labelled_pixels"] + report["overall"]["ignored_pixels"] == 4 * pixels
    assert report["montage"] == str(montage)
    with Image.open(montage) as image:
        assert image.mode == "RGB"
        size = image.size
    texts = ["1 m\ncar00", "2 m\nuav02", "3 m\nuav03", "test\nuav_test2"]
    layout = montage_layout(airsim_spec, texts, default_font())
    assert size == (layout.width, layout.height)
    assert layout.rows == 4 and layout.width > 2 * 20 and layout.height > 4 * 12
    assert [p.name for p in montage.parent.iterdir()] == ["montage.png"]


def test_airs_report(airs_spec: DatasetSpec, tmp_path: Path) -> None:
    report = inspect_dataset(airs_spec, tmp_path / "m.png")
    ground, second, _ = report["heights"]
    assert ground["train"]["frames"] == 3 and ground["eval"] is None
    assert second["train"] == {"list": "uav02", "csv": "uav02.csv", "frames": 4, "labelled": False}
    assert second["eval"]["frames"] == 2 and second["share_lists"] == ["uav02_test_gt"]
    assert second["labelled_pixels"] + second["ignored_pixels"] == 2 * 12 * 20
    assert report["test"] is None
    _shares_sum_to_one(report["overall"])
    assert report["overall"]["share_lists"] == ["uav01_labeled", "uav02_test_gt", "uav03_test_gt"]
    with Image.open(tmp_path / "m.png") as image:
        assert image.size[0] > 2 * 20 and image.size[1] > 3 * 12


def test_format_report(airsim_spec: DatasetSpec, tmp_path: Path) -> None:
    text = format_report(inspect_dataset(airsim_spec, tmp_path / "m.png"))
    lines = text.splitlines()
    header = next(line for line in lines if line.lstrip().startswith("Plant"))
    assert header.split() == [*airsim_spec.classes, "ignored"]
    assert any(line.startswith("test") and "uav_test2" in line for line in lines)
    assert any(line.startswith("all ") for line in lines)
    row = next(line for line in lines if line.startswith("2 m") and "uav02" not in line)
    total = sum(float(v) for v in row.split()[2:-1])
    assert math.isclose(total, 100.0, abs_tol=0.1 * len(airsim_spec.classes))


def test_inspect_reports_bad_labels(airsim_spec: DatasetSpec, airsim_root: Path, tmp_path: Path) -> None:
    label = airsim_root / "uav03/semantic/000001.png"
    Image.new("RGB", (40, 24)).save(label)
    with pytest.raises(DataError, match="single-channel"):
        inspect_dataset(airsim_spec, tmp_path / "m.png")
    assert not (tmp_path / "m.png").exists()


def test_montage_without_a_font(airsim_spec: DatasetSpec, tmp_path: Path,
                                monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr("g2a.data.inspect.default_font", lambda: None)
    report = inspect_dataset(airsim_spec, tmp_path / "m.png")
    layout = montage_layout(airsim_spec, ["1 m\ncar00", "2 m\nuav02", "3 m\nuav03", "test\nuav_test2"])
    with Image.open(report["montage"]) as image:
        assert image.size == (layout.width, layout.height)


def test_pixel_shares_are_of_the_labelled_pixels_and_the_ignored_share_of_all() -> None:
    shares, ignored = pixel_shares(np.array([3, 1, 0, 4, 0]), 3)  # ids 3 and 4 are not classes
    assert shares.tolist() == [0.75, 0.25, 0.0] and ignored == 0.5
    shares, ignored = pixel_shares(np.zeros(4, np.int64), 3)
    assert shares.tolist() == [0.0, 0.0, 0.0] and ignored == 0.0
