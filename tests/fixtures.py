"""Builders of tiny, random but valid data sets in the AirSim-Drone and AIRs-Street layouts, and configs.

Import from tests (pytest puts this folder on sys.path): `from fixtures import make_airsim_fixture, ...`.
Labels are blocky random class ids with a sprinkle of ignore pixels; images are the class colours plus
noise, so a montage of them looks like its labels.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from PIL import Image

SHIPPED_CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def _shipped(name: str) -> tuple[tuple[str, ...], int, tuple[tuple[int, ...], ...]]:
    """Classes, ignore index and palette of data set `name` as config/config.yaml ships it (fixtures match it)."""
    entry = yaml.safe_load(SHIPPED_CONFIG.read_text())["datasets"][name]
    return tuple(entry["classes"]), int(entry["ignore_index"]), tuple(tuple(rgb) for rgb in entry["palette"])


AIRSIM_CLASSES, AIRSIM_IGNORE, AIRSIM_PALETTE = _shipped("airsim")
AIRS_CLASSES, AIRS_IGNORE, AIRS_PALETTE = _shipped("airs")
AIRSIM_TEST_CSV = "test/uav_test2.csv"
BLOCK = 4  # labels are constant over BLOCK x BLOCK cells


# --- small writers --------------------------------------------------------------------------------------
def write_png(path: Path, array: np.ndarray) -> Path:
    """Write a uint8/uint16 array as PNG (mode inferred: (H, W) -> L or I;16, (H, W, 3|4) -> RGB/RGBA)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.ascontiguousarray(array)).save(path, format="PNG")
    return path


def write_csv(path: Path, rows: Sequence[Sequence[str]]) -> Path:
    """Write a header-less CSV of path rows."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("".join(",".join(row) + "\n" for row in rows))
    return path


def write_config(path: Path, config: dict[str, Any]) -> Path:
    """Dump a config dict as YAML (for CLI tests)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def random_label(rng: np.random.Generator, size: tuple[int, int], num_classes: int, ignore_index: int,
                 ignore_share: float = 0.05) -> np.ndarray:
    """A blocky (H, W) uint8 map of random class ids with about `ignore_share` ignore pixels."""
    height, width = size
    cells = rng.integers(0, num_classes, size=(-(-height // BLOCK), -(-width // BLOCK)), dtype=np.uint8)
    label = np.kron(cells, np.ones((BLOCK, BLOCK), dtype=np.uint8))[:height, :width].copy()
    label[rng.random(size) < ignore_share] = ignore_index
    return label


def image_for(rng: np.random.Generator, label: np.ndarray, palette: Sequence[Sequence[int]]) -> np.ndarray:
    """An (H, W, 3) uint8 image: each pixel its class colour plus noise; ignore pixels mid-gray."""
    table = np.full((256, 3), 128, dtype=np.int16)
    table[: len(palette)] = np.asarray(palette, dtype=np.int16)
    noisy = table[label] + rng.integers(-20, 21, size=(*label.shape, 3))
    return np.clip(noisy, 0, 255).astype(np.uint8)


def _write_frame(root: Path, rng: np.random.Generator, image_rel: str, label_rel: str | None,
                 size: tuple[int, int], palette: Sequence[Sequence[int]], ignore_index: int) -> None:
    label = random_label(rng, size, len(palette), ignore_index)
    write_png(root / image_rel, image_for(rng, label, palette))
    if label_rel is not None:
        write_png(root / label_rel, label)


# --- layouts --------------------------------------------------------------------------------------------
def sequence_names(layout: str, heights: Sequence[float]) -> list[str]:
    """Sequence folder names as the public data sets name them: AirSim car00, uav02..; AIRs uav01, uav02.."""
    if layout == "airsim":
        return ["car00"] + [f"uav{int(h):02d}" for h in heights[1:]]
    return [f"uav{int(h):02d}" for h in heights]


def make_airsim_fixture(root: Path, heights: Sequence[float] = (1, 2, 3), frames: int = 4,
                        size: tuple[int, int] = (24, 40), with_test: bool = True, seed: int = 0,
                        test_frames: int | None = None, public: bool = False) -> Path:
    """An AirSim-Drone layout: <seq>/images, <seq>/semantic, <seq>.csv (2 columns, root-relative) per
    height, and test/ with test/uav_test2.csv whose paths are relative to test/. 9 classes, ignore 9.

    `public`: as the public code reads the data set: each <seq>.csv's rows relative to <seq>/, and the test
    list at the root (uav_test2.csv), its rows relative to test/.
    """
    root = Path(root)
    rng = np.random.default_rng(seed)
    for sequence in sequence_names("airsim", heights):
        rows = []
        for i in range(frames):
            image, label = f"{sequence}/images/{i:06d}.png", f"{sequence}/semantic/{i:06d}.png"
            _write_frame(root, rng, image, label, size, AIRSIM_PALETTE, AIRSIM_IGNORE)
            rows.append((image.removeprefix(f"{sequence}/"), label.removeprefix(f"{sequence}/")) if public
                        else (image, label))
        write_csv(root / f"{sequence}.csv", rows)
    if with_test:
        rows = []
        for i in range(frames if test_frames is None else test_frames):
            image, label = f"images/{i:06d}.png", f"semantic/{i:06d}.png"
            _write_frame(root / "test", rng, image, label, size, AIRSIM_PALETTE, AIRSIM_IGNORE)
            rows.append((image, label))
        write_csv(root / (Path(AIRSIM_TEST_CSV).name if public else AIRSIM_TEST_CSV), rows)
    return root


def make_airs_fixture(root: Path, heights: Sequence[float] = (1, 2, 3), frames: int = 4,
                      size: tuple[int, int] = (24, 40), labelled_frames: int = 3, eval_frames: int = 2,
                      seed: int = 0) -> Path:
    """An AIRs-Street layout: uav01_labeled.csv (2 columns) for the ground; per flight height uav0X.csv
    (1 column, images only) and uav0X_test_gt.csv (2 columns). 13 classes, ignore 255."""
    root = Path(root)
    rng = np.random.default_rng(seed)
    names = sequence_names("airs", heights)
    for k, sequence in enumerate(names):
        count = labelled_frames if k == 0 else frames
        rows = []
        for i in range(count):
            image = f"{sequence}/images/{i:06d}.png"
            label = f"{sequence}/labels/{i:06d}.png" if k == 0 else None
            _write_frame(root, rng, image, label, size, AIRS_PALETTE, AIRS_IGNORE)
            rows.append((image, label) if label else (image,))
        write_csv(root / (f"{sequence}_labeled.csv" if k == 0 else f"{sequence}.csv"), rows)
        if k == 0:
            continue
        rows = []
        for i in range(eval_frames):
            image, label = f"{sequence}/gt/images/{i:06d}.png", f"{sequence}/gt/labels/{i:06d}.png"
            _write_frame(root, rng, image, label, size, AIRS_PALETTE, AIRS_IGNORE)
            rows.append((image, label))
        write_csv(root / f"{sequence}_test_gt.csv", rows)
    return root


def fixture_config(root: Path, layout: str, heights: Sequence[float] = (1, 2, 3),
                   resolution: tuple[int, int] = (12, 20), name: str = "fixture",
                   with_test: bool | None = None, results: str | Path = "results") -> dict[str, Any]:
    """A full config (validated by g2a.config.validate) with one data set `name` over a fixture at `root`."""
    from g2a.config import validate

    airsim = layout == "airsim"
    entry: dict[str, Any] = {
        "layout": layout,
        "root": str(Path(root).resolve()),
        "resolution": list(resolution),
        "classes": list(AIRSIM_CLASSES if airsim else AIRS_CLASSES),
        "ignore_index": AIRSIM_IGNORE if airsim else AIRS_IGNORE,
        "palette": [list(rgb) for rgb in (AIRSIM_PALETTE if airsim else AIRS_PALETTE)],
        "heights": [{"height": h, "sequence": s} for h, s in zip(heights, sequence_names(layout, heights),
                                                                 strict=True)],
    }
    if with_test if with_test is not None else airsim:
        entry["test"] = {"csv": AIRSIM_TEST_CSV}  # as config/config.yaml (rows relative to test/: the layout's base)
    return validate(copy.deepcopy({"results": str(results), "datasets": {name: entry}}))
