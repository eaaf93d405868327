"""CSV frame lists of both layouts: parsing, path resolution and every defect's message."""

from __future__ import annotations

import dataclasses
import shutil
from pathlib import Path

import pytest
from fixtures import fixture_config, make_airsim_fixture, write_csv

from g2a.config import dataset_spec
from g2a.data.layouts import FrameRef, csv_path, listed_csv, read_frame_list
from g2a.data.spec import DatasetSpec, FrameList
from g2a.errors import ConfigError, DataError


def _error(spec: DatasetSpec, fl: FrameList) -> str:
    with pytest.raises(DataError) as info:
        read_frame_list(spec, fl)
    text = str(info.value)
    assert "\n" not in text and "Fix:" in text
    return text


def test_airsim_lists_resolve_against_the_root(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    refs = read_frame_list(airsim_spec, airsim_spec.ground.train)
    assert len(refs) == 4
    assert refs[0] == FrameRef(image=airsim_root / "car00/images/000000.png",
                               label=airsim_root / "car00/semantic/000000.png",
                               listed="car00/images/000000.png", row=1)
    assert all(ref.image.is_file() and ref.label is not None and ref.label.is_file() for ref in refs)


def test_airsim_test_list_is_relative_to_its_folder(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    assert airsim_spec.test is not None and airsim_spec.test.csv == "test/uav_test2.csv"
    refs = read_frame_list(airsim_spec, airsim_spec.test)
    assert [ref.listed for ref in refs][:2] == ["images/000000.png", "images/000001.png"]
    assert refs[0].image == airsim_root / "test/images/000000.png"
    assert refs[0].label == airsim_root / "test/semantic/000000.png"


def test_the_public_codes_airsim_layout_resolves_with_the_default_lists(tmp_path: Path) -> None:
    """As the public code reads AirSim-Drone: `car00.csv`'s rows relative to car00/ (the layout's default
    base), the test list at the root as uav_test2.csv with rows relative to test/ (config.yaml's base)."""
    root = make_airsim_fixture(tmp_path / "airsim", public=True)
    config = fixture_config(root, "airsim")  # test: {csv: test/uav_test2.csv}, as config.yaml (base test)
    spec = dataset_spec(config, "fixture")
    ground = read_frame_list(spec, spec.ground.train)
    assert ground[0].listed == "images/000000.png" and ground[0].image == root / "car00/images/000000.png"
    flight = spec.flight[0]
    assert flight.train == flight.eval and flight.train.base == "uav02"
    assert read_frame_list(spec, flight.eval)[0].label == root / "uav02/semantic/000000.png"
    assert spec.test is not None and csv_path(spec, spec.test) == root / "uav_test2.csv"
    assert listed_csv(spec, spec.test) == "uav_test2.csv", "what a store records and a message names: the file read"
    assert read_frame_list(spec, spec.test)[0].image == root / "test/images/000000.png"
    config["datasets"]["fixture"]["test"] = {"csv": "test/uav_test2.csv", "base": ""}  # without the base
    message = _error(dataset_spec(config, "fixture"), dataset_spec(config, "fixture").test)
    assert "images/000000.png" in message and "`base`" in message
    write_csv(root / "test/uav_test2.csv", [("images/000001.png", "semantic/000001.png")])
    assert csv_path(spec, spec.test) == root / "test/uav_test2.csv", "where the config puts it comes first"
    # only the test list is looked for at the root: any other list missing where the config puts it is an error
    config["datasets"]["fixture"]["heights"][1]["train"] = {"csv": "splits/uav02.csv", "name": "uav02_train"}
    split = dataset_spec(config, "fixture")
    assert csv_path(split, split.flight[0].train) == root / "splits/uav02.csv"
    assert "not found" in _error(split, split.flight[0].train)


def test_an_overridden_list_keeps_its_roles_defaults_and_a_clash_names_what_differs(tmp_path: Path) -> None:
    """A flight height's train list named alone stays the same list as its eval (labelled, base); two lists of
    one store name that differ say in what, and how to part them."""
    config = fixture_config(make_airsim_fixture(tmp_path / "airsim", public=True), "airsim")
    config["datasets"]["fixture"]["heights"][1]["train"] = "uav02.csv"
    spec = dataset_spec(config, "fixture")
    assert spec.flight[0].train == spec.flight[0].eval
    config["datasets"]["fixture"]["heights"][1]["train"] = {"csv": "uav02.csv", "labelled": False}
    with pytest.raises(ConfigError, match=r"labelled False / True.*own `name:`"):
        dataset_spec(config, "fixture").frame_lists()
    config["datasets"]["fixture"]["heights"][1]["eval"] = {"csv": "my lists/uav 02.csv"}
    with pytest.raises(ConfigError, match=r"store name 'uav 02'.*`name:`"):
        dataset_spec(config, "fixture").frame_lists()


def test_base_folder_is_tried_after_the_root(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    write_csv(airsim_root / "lists/extra.csv", [("images/000001.png", "semantic/000001.png")])
    fl = FrameList(name="extra", csv="lists/extra.csv", labelled=True, base="test")
    (ref,) = read_frame_list(airsim_spec, fl)
    assert ref.image == airsim_root / "test/images/000001.png"


def test_a_row_naming_a_file_under_the_root_and_under_the_base_is_refused(airsim_spec: DatasetSpec,
                                                                          airsim_root: Path) -> None:
    """Frame names repeat across sequences: a row that names root/images/x.png and test/images/x.png alike is
    not silently the root's."""
    (airsim_root / "images").mkdir()
    shutil.copy(airsim_root / "test/images/000001.png", airsim_root / "images/000001.png")
    write_csv(airsim_root / "lists/extra.csv", [("images/000001.png", "semantic/000001.png")])
    fl = FrameList(name="extra", csv="lists/extra.csv", labelled=True, base="test")
    with pytest.raises(DataError, match=r"row 1: image file 'images/000001.png' is found under more than one "
                                        r"folder: .*images/000001.png, .*test/images/000001.png") as info:
        read_frame_list(airsim_spec, fl)
    assert info.value.path == airsim_root / "lists/extra.csv" and "base: folder" in info.value.fix
    # written with a leading slash, as the public code joins it as text: not a file itself, so the same choice
    assert not Path("/images/000001.png").exists()
    write_csv(airsim_root / "lists/extra.csv", [("/images/000001.png", "semantic/000001.png")])
    with pytest.raises(DataError, match=r"image file '/images/000001.png' is found under more than one folder"):
        read_frame_list(airsim_spec, fl)


def test_airs_lists(airs_spec: DatasetSpec, airs_root: Path) -> None:
    ground = read_frame_list(airs_spec, airs_spec.ground.train)
    assert airs_spec.ground.train.csv == "uav01_labeled.csv" and len(ground) == 3
    assert all(ref.label is not None for ref in ground)
    flight = airs_spec.flight[0]
    unlabelled = read_frame_list(airs_spec, flight.train)
    assert flight.train.csv == "uav02.csv" and not flight.train.labelled
    assert len(unlabelled) == 4 and all(ref.label is None for ref in unlabelled)
    assert flight.eval is not None and flight.eval.csv == "uav02_test_gt.csv"
    evaluation = read_frame_list(airs_spec, flight.eval)
    assert len(evaluation) == 2 and evaluation[0].label == airs_root / "uav02/gt/labels/000000.png"


def test_a_missing_evaluation_list_points_to_eval_null(airs_spec: DatasetSpec, airs_root: Path) -> None:
    """A capture without labelled frames at a height: the fix names `eval: null` (not for a training list)."""
    flight = airs_spec.flight[0]
    assert flight.eval is not None
    (airs_root / "uav02_test_gt.csv").unlink()
    assert "eval: null" in _error(airs_spec, flight.eval)
    (airs_root / "uav02.csv").unlink()
    assert "eval: null" not in _error(airs_spec, flight.train)


def test_a_missing_list_a_height_trains_on_does_not_point_to_eval_null(airsim_spec: DatasetSpec,
                                                                        airsim_root: Path) -> None:
    """AirSim-Drone's one list per height is its training and its evaluation list: eval: null would not help."""
    flight = airsim_spec.flight[0]
    assert flight.eval == flight.train
    (airsim_root / "uav02.csv").unlink()
    assert "not found" in _error(airsim_spec, flight.train) and "eval: null" not in _error(airsim_spec, flight.eval)


def test_unlabelled_list_ignores_a_label_column(airs_spec: DatasetSpec, airs_root: Path) -> None:
    write_csv(airs_root / "uav02.csv", [("uav02/images/000000.png", "no/such/label.png")])
    (ref,) = read_frame_list(airs_spec, airs_spec.flight[0].train)
    assert ref.label is None


def test_an_unlabelled_list_separated_by_semicolons_is_named_as_such(airs_spec: DatasetSpec,
                                                                      airs_root: Path) -> None:
    """One cell holding image;label reads as a missing image in an image-only list: the error says why."""
    (airs_root / "uav02.csv").write_text("uav02/images/000000.png;uav02/gt/labels/000000.png\n")
    text = _error(airs_spec, airs_spec.flight[0].train)
    assert "row 1: image file" in text and "(separated by ';'? the lists are comma-separated)" in text
    (airs_root / "uav02.csv").write_text("uav02/images/000000.png\n")
    assert len(read_frame_list(airs_spec, airs_spec.flight[0].train)) == 1


def test_blank_lines_and_spaces_are_tolerated(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    (airsim_root / "car00.csv").write_text(
        "\n car00/images/000000.png , car00/semantic/000000.png\n"
        "\ncar00/images/000001.png,car00/semantic/000001.png,\n"
    )
    refs = read_frame_list(airsim_spec, airsim_spec.ground.train)
    assert [ref.row for ref in refs] == [2, 4]


def test_missing_root(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    shutil.rmtree(airsim_root)
    text = _error(airsim_spec, airsim_spec.ground.train)
    assert str(airsim_root) in text and "root folder does not exist" in text
    assert "README" in text and "g2a synth" in text


def test_missing_csv(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    (airsim_root / "uav02.csv").unlink()
    text = _error(airsim_spec, airsim_spec.flight[0].train)
    assert str(airsim_root / "uav02.csv") in text and "not found" in text


def test_missing_sequence_folder(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    shutil.rmtree(airsim_root / "uav03")
    text = _error(airsim_spec, airsim_spec.flight[1].train)
    assert str(airsim_root / "uav03.csv") in text
    assert "row 1" in text and "uav03/images/000000.png" in text
    assert f"folder {airsim_root / 'uav03'} does not exist" in text


def test_row_pointing_to_a_missing_file(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    (airsim_root / "car00/semantic/000002.png").unlink()
    text = _error(airsim_spec, airsim_spec.ground.train)
    expected = f"{airsim_root / 'car00.csv'}: row 3: label file 'car00/semantic/000002.png' not found"
    assert text.startswith(expected) and "rows name missing files" not in text and "header" not in text


def test_every_missing_row_of_a_list_is_named_at_once(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    """An incomplete sequence is one error naming each missing row, not one run per missing file."""
    rows = len(read_frame_list(airsim_spec, airsim_spec.ground.train))
    for k in (1, 3):
        (airsim_root / f"car00/images/00000{k}.png").unlink()
    text = _error(airsim_spec, airsim_spec.ground.train)
    assert text.startswith(f"{airsim_root / 'car00.csv'}: row 2: image file 'car00/images/000001.png' not found")
    assert f"2 of its {rows} rows name missing files (also rows 4)" in text and "header" not in text


def test_empty_csv(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    (airsim_root / "uav02.csv").write_text("\n\n")
    text = _error(airsim_spec, airsim_spec.flight[0].train)
    assert str(airsim_root / "uav02.csv") in text and "empty" in text


def test_labelled_list_needs_two_columns(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    write_csv(airsim_root / "car00.csv", [("car00/images/000000.png", "car00/semantic/000000.png"),
                                          ("car00/images/000001.png",)])
    text = _error(airsim_spec, airsim_spec.ground.train)
    assert "row 2 has 1 column(s)" in text and "needs 2 columns" in text


def test_three_columns_are_rejected(airs_spec: DatasetSpec, airs_root: Path) -> None:
    write_csv(airs_root / "uav02.csv", [("a.png", "b.png", "c.png")])
    text = _error(airs_spec, airs_spec.flight[0].train)
    assert "row 1 has 3 column(s)" in text


def test_header_row_hint(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    rows = [("image", "label"), ("car00/images/000000.png", "car00/semantic/000000.png")]
    write_csv(airsim_root / "car00.csv", rows)
    assert "no header row" in _error(airsim_spec, airsim_spec.ground.train)


def test_absolute_paths_are_used_as_they_are(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    image, label = airsim_root / "car00/images/000000.png", airsim_root / "car00/semantic/000000.png"
    write_csv(airsim_root / "car00.csv", [(str(image), str(label))])
    (ref,) = read_frame_list(airsim_spec, airsim_spec.ground.train)
    assert ref.image == image
    spec = dataclasses.replace(airsim_spec)
    label.unlink()
    assert "an absolute path" in _error(spec, spec.ground.train)


def test_windows_separators_a_leading_slash_and_semicolons(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    """Rows as other tools write them: backslashes, a leading slash (the public code joins paths as text) are
    found under the bases; a semicolon-separated list is named as such."""
    rows = [("car00\\images\\000000.png", "car00\\semantic\\000000.png"),
            ("/car00/images/000001.png", "/car00/semantic/000001.png")]
    write_csv(airsim_root / "car00.csv", rows)
    refs = read_frame_list(airsim_spec, airsim_spec.ground.train)
    assert [ref.image for ref in refs] == [airsim_root / f"car00/images/00000{k}.png" for k in (0, 1)]
    assert refs[1].label == airsim_root / "car00/semantic/000001.png"
    (airsim_root / "car00.csv").write_text("car00/images/000000.png;car00/semantic/000000.png\n")
    assert "(separated by ';'? the lists are comma-separated)" in _error(airsim_spec, airsim_spec.ground.train)


def test_missing_test_list_file_names_no_false_folder(airsim_spec: DatasetSpec, airsim_root: Path) -> None:
    assert airsim_spec.test is not None
    (airsim_root / "test/images/000001.png").unlink()
    text = _error(airsim_spec, airsim_spec.test)
    assert "row 2: image file 'images/000001.png' not found" in text and "does not exist" not in text
    assert f"looked under {airsim_root}, {airsim_root / 'test'}" in text
