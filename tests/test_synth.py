"""The synthetic street generator: layout on disk, determinism, labels, class shares, height effects."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from g2a.config import load_config
from g2a.data.layouts import read_frame_list
from g2a.data.spec import DatasetSpec, dataset_from_config
from g2a.errors import ConfigError, DataError
from g2a.synth import SynthOptions, generate
from g2a.synth import writer as synth_writer
from g2a.synth.camera import route_pose
from g2a.synth.classes import CLASS_NAMES, NUM_CLASSES, SKY, TARGET_SHARES
from g2a.synth.geometry import PrimitiveList
from g2a.synth.layout import TileBuilder
from g2a.synth.sample import class_shares, route_labels
from g2a.synth.world import World

REPO = Path(__file__).resolve().parents[1]
SMALL = (48, 80)
HEIGHTS = tuple(float(h) for h in range(1, 11))


def synth_spec(root: Path) -> DatasetSpec:
    """The `synth` data set of the shipped config, rooted at `root`."""
    entry = dict(load_config(REPO / "config" / "config.yaml")["datasets"]["synth"])
    entry["root"] = str(root)
    return dataset_from_config("synth", entry)


def tiny(seed: int = 0, frames: int = 3, test_frames: int = 2) -> SynthOptions:
    return SynthOptions(seed=seed, frames_per_height=frames, test_frames=test_frames, resolution=SMALL)


def tree_bytes(root: Path) -> dict[str, bytes]:
    """Every file under root except synth.json (which records wall time), by relative path."""
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file() and p.name != "synth.json"}


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, DatasetSpec, dict]:
    root = tmp_path_factory.mktemp("synth") / "data"
    spec = synth_spec(root)
    summary = generate(root, spec, tiny(), progress=False)
    return root, spec, summary


@functools.cache
def sample_labels(seed: int = 0, frames: tuple[int, ...] = tuple(range(0, 120, 10))) -> np.ndarray:
    """Labels (heights, frames, H, W) rendered in memory along the route of the training world."""
    return route_labels(seed, 0, SMALL, HEIGHTS, frames)


# --- options ------------------------------------------------------------------------------------------
def test_options_from_config_and_replace() -> None:
    options = SynthOptions.from_config({"seed": 3, "frames_per_height": 5, "resolution": [32, 48], "workers": 2})
    assert options == SynthOptions(seed=3, frames_per_height=5, test_frames=200, resolution=(32, 48), workers=2)
    assert options.replace(seed=4, resolution=[16, 24]).resolution == (16, 24)
    assert SynthOptions.from_config({}) == SynthOptions()
    with pytest.raises(ConfigError, match="frames"):
        SynthOptions.from_config({"frames": 3})
    with pytest.raises(ConfigError, match="workers"):
        SynthOptions(workers=0)
    assert SynthOptions.from_config({"view_distance": 600}).view_distance == 600.0
    with pytest.raises(ConfigError, match="view_distance"):
        SynthOptions(view_distance=0.0)


# --- layout on disk -----------------------------------------------------------------------------------
def test_layout_and_lists(generated: tuple[Path, DatasetSpec, dict]) -> None:
    root, spec, _ = generated
    for h in spec.heights:
        seq = h.sequence
        rows = (root / f"{seq}.csv").read_text().splitlines()  # relative to the sequence folder, as the public lists
        assert rows == [f"images/{seq}_{k:05d}.png,semantic/{seq}_{k:05d}.png" for k in range(3)]
        for row in rows:
            image_path, label_path = row.split(",")
            image, label = Image.open(root / seq / image_path), Image.open(root / seq / label_path)
            assert image.mode == "RGB" and label.mode == "L"
            assert image.size == label.size == (SMALL[1], SMALL[0])
    test_rows = (root / "test" / "uav_test2.csv").read_text().splitlines()
    assert test_rows == [f"images/test_{k:05d}.png,semantic/test_{k:05d}.png" for k in range(2)]
    assert all((root / "test" / p).is_file() for row in test_rows for p in row.split(","))
    expected = {f"{h.sequence}.csv" for h in spec.heights} | {h.sequence for h in spec.heights}
    assert {p.name for p in root.iterdir()} == expected | {"test", "synth.json", ".g2a-synth"}
    assert not [p for p in root.parent.iterdir() if p.name.startswith(".")]  # no temporary folder left


@pytest.mark.parametrize("test", [{"csv": "test/uav_test2.csv"}, {"csv": "uav_test2.csv"},
                                  {"csv": "lists/random.csv", "base": "lists"}], ids=["in-test", "at-root", "base"])
def test_each_list_is_written_as_the_reader_will_resolve_it(tmp_path: Path, test: dict[str, str]) -> None:
    """Rows relative to the sequence folder where the reader looks there (the list's base or its own folder),
    else to the root: a synth data set's own test list, anywhere, is read back (the files stubbed here)."""
    entry = {**load_config(REPO / "config" / "config.yaml")["datasets"]["synth"], "root": str(tmp_path), "test": test}
    spec = dataset_from_config("synth", entry)
    plans = synth_writer.plan_sequences(spec, tiny())
    for plan in plans:
        for k in range(len(plan.heights)):
            for relative in (plan.image(k), plan.label(k)):
                (tmp_path / relative).parent.mkdir(parents=True, exist_ok=True)
                (tmp_path / relative).touch()
    synth_writer._write_lists(tmp_path, plans)
    assert (tmp_path / "uav02.csv").read_text().startswith("images/uav02_00000.png,semantic/uav02_00000.png\n")
    refs = read_frame_list(spec, spec.test)
    assert [ref.image for ref in refs] == [tmp_path / plans[-1].image(k) for k in range(2)]


def test_a_list_shared_by_lists_of_two_bases_is_written_from_the_root(tmp_path: Path) -> None:
    entry = dict(load_config(REPO / "config" / "config.yaml")["datasets"]["synth"], root=str(tmp_path))
    entry["heights"] = [dict(h) for h in entry["heights"]]
    entry["heights"][1]["train"] = {"csv": "uav02.csv", "base": "", "name": "uav02_train"}
    plans = synth_writer.plan_sequences(dataset_from_config("synth", entry), tiny())
    synth_writer._write_lists(tmp_path, plans)
    assert (tmp_path / "uav02.csv").read_text().startswith("uav02/images/uav02_00000.png,")


def test_reader_accepts_output(generated: tuple[Path, DatasetSpec, dict]) -> None:
    _, spec, _ = generated
    for fl in spec.frame_lists():
        refs = read_frame_list(spec, fl)
        assert refs and all(r.image.is_file() and r.label is not None and r.label.is_file() for r in refs)


def test_summary(generated: tuple[Path, DatasetSpec, dict]) -> None:
    root, spec, summary = generated
    assert json.loads((root / "synth.json").read_text()) == summary
    assert summary["options"]["resolution"] == list(SMALL)
    assert summary["heights"] == list(HEIGHTS)
    assert summary["frames"] == 3 * len(spec.heights) + 2
    assert summary["sequences"]["uav05"]["frames"] == 3 and summary["sequences"]["uav05"]["height"] == 5.0
    test = summary["sequences"]["test"]
    assert test["height"] == "random" and 2.0 <= test["height_range"][0] <= test["height_range"][1] <= 10.0
    assert set(summary["class_shares"]) == set(CLASS_NAMES)
    assert abs(sum(summary["class_shares"].values()) - 1.0) < 1e-4  # of the labelled pixels, rounded to 5 digits
    assert summary["frames_per_second"] > 0 and summary["g2a_version"]


def test_labels_are_class_ids(generated: tuple[Path, DatasetSpec, dict]) -> None:
    root, spec, _ = generated
    labels = sorted(root.rglob("semantic/*.png"))
    assert len(labels) == 3 * len(spec.heights) + 2  # tiny(): 3 frames a height, 2 test frames
    for path in labels:
        assert np.asarray(Image.open(path)).max() < NUM_CLASSES


# --- determinism and atomicity ------------------------------------------------------------------------
def test_same_seed_same_bytes(generated: tuple[Path, DatasetSpec, dict], tmp_path: Path) -> None:
    root, _, _ = generated
    again = tmp_path / "again"
    generate(again, synth_spec(again), tiny(), progress=False)
    assert tree_bytes(again) == tree_bytes(root)


def test_other_seed_other_images(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    generate(a, synth_spec(a), tiny(seed=0, frames=1, test_frames=1), progress=False)
    generate(b, synth_spec(b), tiny(seed=1, frames=1, test_frames=1), progress=False)
    files_a, files_b = tree_bytes(a), tree_bytes(b)
    assert files_a.keys() == files_b.keys()
    pngs = [name for name in files_a if name.endswith(".png")]
    assert all(files_a[n] != files_b[n] for n in pngs)


def test_world_does_not_depend_on_frame_count(generated: tuple[Path, DatasetSpec, dict], tmp_path: Path) -> None:
    root, _, _ = generated
    longer = tmp_path / "longer"
    generate(longer, synth_spec(longer), tiny(frames=4, test_frames=0), progress=False)
    for name in ("car00/images/car00_00002.png", "uav10/semantic/uav10_00001.png"):
        assert (longer / name).read_bytes() == (root / name).read_bytes()


@pytest.mark.slow
def test_workers_give_the_same_bytes(tmp_path: Path) -> None:
    one, two = tmp_path / "one", tmp_path / "two"
    generate(one, synth_spec(one), tiny(frames=2, test_frames=2), progress=False)
    generate(two, synth_spec(two), tiny(frames=2, test_frames=2).replace(workers=2), progress=False)
    assert tree_bytes(one) == tree_bytes(two)


def test_existing_root_needs_force(tmp_path: Path) -> None:
    root = tmp_path / "data"
    spec = synth_spec(root)
    generate(root, spec, tiny(frames=1, test_frames=0), progress=False)
    (root / "old").mkdir()
    with pytest.raises(DataError, match="--force") as caught:
        generate(root, spec, tiny(frames=1, test_frames=0), progress=False)
    assert str(root) in str(caught.value)
    assert (root / "old").is_dir()
    generate(root, spec, tiny(frames=1, test_frames=0), force=True, progress=False)
    assert not (root / "old").exists() and (root / "car00.csv").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data"]


def test_force_moves_a_folder_that_synth_did_not_make_aside(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    root = tmp_path / "data"
    (root / "car00" / "images").mkdir(parents=True)
    (root / "car00" / "images" / "0001.png").write_bytes(b"a user's own frame")
    generate(root, synth_spec(root), tiny(frames=1, test_frames=0), force=True, progress=False)
    kept = [p for p in tmp_path.iterdir() if p.name.startswith("data.kept-")]
    assert len(kept) == 1 and (kept[0] / "car00" / "images" / "0001.png").read_bytes() == b"a user's own frame"
    assert (root / "synth.json").is_file() and "not deleted" in caplog.text and str(kept[0]) in caplog.text
    caplog.clear()
    (root / "synth.json").unlink()  # as Snakemake removes the synth rule's output before rerunning it
    generate(root, synth_spec(root), tiny(frames=1, test_frames=0), force=True, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data", kept[0].name]  # its own tree: replaced
    assert "not deleted" not in caplog.text


def test_failure_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(task: synth_writer.Task) -> None:
        raise RuntimeError("renderer broke")

    monkeypatch.setattr(synth_writer, "render_task", broken)
    root = tmp_path / "data"
    with pytest.raises(RuntimeError, match="renderer broke"):
        generate(root, synth_spec(root), tiny(frames=1, test_frames=0), progress=False)
    assert list(tmp_path.iterdir()) == []


def test_a_full_disk_while_rendering_is_one_clear_error_and_leaves_nothing(tmp_path: Path,
                                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    def disk_full(task: synth_writer.Task) -> None:
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(synth_writer, "render_task", disk_full)
    root = tmp_path / "data"
    with pytest.raises(DataError, match="No space left on device") as caught:
        generate(root, synth_spec(root), tiny(frames=1, test_frames=0), progress=False)
    assert caught.value.path == root and "free disk space" in str(caught.value)
    assert list(tmp_path.iterdir()) == []


def test_rejects_other_classes(tmp_path: Path) -> None:
    spec = synth_spec(tmp_path / "data")
    other = DatasetSpec(**{**spec.__dict__, "classes": spec.classes[::-1]})
    with pytest.raises(ConfigError, match="classes"):
        generate(tmp_path / "data", other, tiny(frames=1), progress=False)


# --- what the frames show -----------------------------------------------------------------------------
def test_every_class_present_and_shares_near_the_paper() -> None:
    overall = class_shares(sample_labels())
    assert (overall > 0).all(), dict(zip(CLASS_NAMES, overall.round(4), strict=True))
    largest = sorted(TARGET_SHARES, key=TARGET_SHARES.get, reverse=True)[:5]
    for name in largest:
        share = overall[CLASS_NAMES.index(name)]
        assert TARGET_SHARES[name] / 2 <= share <= TARGET_SHARES[name] * 2, (name, share)


@pytest.mark.parametrize(("point", "expected"), [
    ((0.5, 0.5, 0.5), [True, False, False]),    # inside the box only
    ((3.0, 0.4, 1.0), [False, True, False]),    # inside the cylinder
    ((3.0, 0.9, 1.0), [False, False, False]),   # in the cylinder's bounding box, outside its radius
    ((6.0, 0.0, 1.9), [False, False, True]),    # inside the ellipsoid, near its top
    ((6.9, 0.9, 1.0), [False, False, False]),   # in the ellipsoid's bounding box, outside it
])
def test_primitives_contains_each_kind(point: tuple[float, float, float], expected: list[bool]) -> None:
    prims = PrimitiveList()
    prims.box((0.0, 0.0, 0.0), (1.0, 1.0, 1.0), 0, (0.5, 0.5, 0.5))
    prims.cylinder(3.0, 0.0, 0.5, 0.0, 2.0, 0, (0.5, 0.5, 0.5))
    prims.ellipsoid((6.0, 0.0, 1.0), (1.0, 1.0, 1.0), 0, (0.5, 0.5, 0.5))
    assert prims.freeze().contains(point).tolist() == expected


@pytest.mark.parametrize("world_id", [synth_writer.TRAIN_WORLD, synth_writer.TEST_WORLD])
@pytest.mark.parametrize("seed", [0, 56])  # 56: a narrow road (5.43 m a half), the route 0.21 m from a parked car
def test_the_camera_never_flies_into_an_object(world_id: int, seed: int) -> None:
    world = World(seed, world_id)
    for k in range(0, 240, 2):
        for h in HEIGHTS:
            pose = route_pose(world.params, k, h)
            prims, _, _ = world.prims_between(pose.x - 1.0, pose.x + 1.0)
            inside = prims.contains((pose.x, pose.y, pose.z))
            assert not inside.any(), (k, h, [CLASS_NAMES[c] for c in prims.cls[inside]])


def test_view_changes_with_height() -> None:
    per_height = np.stack([class_shares(labels) for labels in sample_labels()])
    road, plant, ground = (per_height[:, CLASS_NAMES.index(c)] for c in ("Road", "Plant", "Ground"))
    sky = per_height[:, SKY]
    # Fixed pitch: the horizon stays put, so low objects sink below it and the sky share grows with height.
    assert sky[-1] > sky[0] + 0.05
    assert (np.diff(sky) > -0.01).all()
    # Looking down from higher up, the road in front covers less of the frame, lawns and yards more.
    assert (np.diff(road) < 0.005).all() and road[-1] < 0.5 * road[0]
    assert plant[-1] > plant[0] + 0.1 and ground[5] > ground[0]


def test_neighbouring_heights_look_alike() -> None:
    labels = sample_labels()
    agree = np.array([[(labels[i] == labels[j]).mean() for j in range(len(HEIGHTS))] for i in range(len(HEIGHTS))])
    adjacent = np.diag(agree, 1)
    from_ground = agree[0]
    assert (np.diff(from_ground) < 0).all()  # the 1 m view drifts away steadily with height
    assert adjacent.min() > 0.65
    for i in range(len(HEIGHTS) - 5):
        assert agree[i, i + 1] > agree[i, i + 5] + 0.1
    assert adjacent.max() - adjacent.min() < 0.2  # no single step dominates the change


def test_a_longer_view_distance_draws_far_objects_where_the_default_shows_sky() -> None:
    from g2a.synth.render import VIEW_DISTANCE, Renderer

    world = World(0, 0)
    near, far = Renderer(world, *SMALL), Renderer(world, *SMALL, view_distance=4 * VIEW_DISTANCE)
    changed = total = 0
    for k in (0, 60, 120):
        pose = route_pose(world.params, k, 1.0)
        (_, near_label), (_, far_label) = (r.render(pose, np.random.default_rng(k)) for r in (near, far))
        differ = near_label != far_label
        assert (near_label[differ] == SKY).mean() > 0.8  # what the cull leaves out shows as sky
        changed, total = changed + differ.sum(), total + differ.size
    assert 0 < changed / total < 0.05  # far objects are small: a few pixels of the 1 m view


@pytest.mark.parametrize("width", [4.0, 5.0, 6.5, 8.0])
def test_narrow_plots_are_filled(width: float) -> None:
    """Every kind of plot fills the narrowest plots a frontage can leave (4 m), its objects centred on it."""
    params = World(0, synth_writer.TRAIN_WORLD).params
    for fill in ("_house", "_shop", "_park", "_lot"):
        builder = TileBuilder(params, 0, np.random.default_rng(7))
        getattr(builder, fill)(10.0, 10.0 + width, -1, params.boundary(0))
        prims = builder.out.freeze()
        lo, hi = prims.bounds()
        assert len(prims.cls) > 0, fill
        centre_x = (lo[:, 0] + hi[:, 0]) / 2
        assert centre_x.min() >= 10.0 - 1.0 and centre_x.max() <= 10.0 + width + 1.0, fill
