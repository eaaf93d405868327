"""DatasetSpec built from the config: heights must be distinct and ordered; layouts' default lists."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import yaml
from fixtures import fixture_config

from g2a.config import dataset_spec, load_config, validate
from g2a.data.spec import STORE_NAME
from g2a.errors import ConfigError


def _entry(tmp_path: Path, heights: list[tuple[float, str]]) -> dict:
    config = fixture_config(tmp_path, "airsim")
    config["datasets"]["fixture"]["heights"] = [{"height": h, "sequence": s} for h, s in heights]
    return config


def test_duplicate_heights_are_rejected(tmp_path: Path) -> None:
    config = _entry(tmp_path, [(1, "car00"), (2, "uav02"), (2, "uav03")])
    with pytest.raises(ConfigError) as info:
        dataset_spec(config, "fixture")
    expected = "datasets.fixture.heights lists height(s) 2 m more than once. Fix: give each height once"
    assert str(info.value) == expected


def test_a_frame_list_of_two_heights_or_of_a_height_and_the_test_is_rejected(tmp_path: Path) -> None:
    config = _entry(tmp_path, [(1, "car00"), (2, "uav02"), (3, "uav03")])
    config["datasets"]["fixture"]["heights"][2]["train"] = {"csv": "uav02.csv", "base": "uav02"}
    with pytest.raises(ConfigError, match=r"give the frame list uav02.csv \(rows under uav02/\) to 2 m and 3 m.*"
                                          r"a list of its own frames"):
        dataset_spec(config, "fixture")
    config = _entry(tmp_path, [(1, "car00"), (2, "uav02"), (3, "uav03")])
    config["datasets"]["fixture"]["heights"][2]["train"] = {"csv": "./uav02.csv", "name": "another", "base": "uav02"}
    with pytest.raises(ConfigError, match=r"give the frame list uav02.csv \(rows under uav02/\) to 2 m and 3 m"):
        dataset_spec(config, "fixture")
    config = _entry(tmp_path, [(1, "car00"), (2, "uav02"), (3, "uav03")])
    config["datasets"]["fixture"]["test"] = {"csv": "uav03.csv", "base": "uav03"}
    with pytest.raises(ConfigError, match=r"test is the frame list uav03.csv \(rows under uav03/\), as the 3 m "
                                          r"height's"):
        dataset_spec(config, "fixture")


def test_a_list_path_is_kept_as_written_and_a_sequence_name_gets_csv(tmp_path: Path) -> None:
    config = _entry(tmp_path, [(1, "car00"), (2, "uav02"), (3, "uav03")])
    config["datasets"]["fixture"]["heights"][1]["train"] = "lists/H02.CSV"
    config["datasets"]["fixture"]["heights"][2]["train"] = "lists/uav03"
    spec = dataset_spec(config, "fixture")
    assert [h.train.csv for h in spec.flight] == ["lists/H02.CSV", "lists/uav03.csv"]
    assert [h.train.name for h in spec.flight] == ["H02", "uav03"]
    dotted = dataset_spec(_entry(tmp_path, [(1, "car00"), (2.5, "uav2.5"), (3, "uav3.0")]), "fixture")
    assert [(h.train.csv, h.train.name) for h in dotted.flight] == [("uav2.5.csv", "uav2.5"), ("uav3.0.csv", "uav3.0")]


def test_out_of_order_heights_are_rejected(tmp_path: Path) -> None:
    config = _entry(tmp_path, [(1, "car00"), (3, "uav03"), (2, "uav02")])
    pattern = r"heights are out of order \(1, 3, 2\).*from the ground view upwards"
    with pytest.raises(ConfigError, match=pattern):
        dataset_spec(config, "fixture")


def test_default_lists_of_both_layouts(tmp_path: Path) -> None:
    airsim = dataset_spec(fixture_config(tmp_path, "airsim"), "fixture")
    assert [fl.name for fl in airsim.frame_lists()] == ["car00", "uav02", "uav03", "uav_test2"]
    assert airsim.ground.eval is None and airsim.flight[0].train == airsim.flight[0].eval
    airs = dataset_spec(fixture_config(tmp_path, "airs"), "fixture")
    assert [fl.name for fl in airs.frame_lists()] == [
        "uav01_labeled", "uav02", "uav02_test_gt", "uav03", "uav03_test_gt"]
    assert airs.test is None and not airs.flight[0].train.labelled


def test_repository_config_is_valid() -> None:
    config = load_config(Path(__file__).resolve().parents[1] / "config" / "config.yaml")
    for name in ("synth", "airsim", "airs"):
        spec = dataset_spec(config, name)
        assert spec.heights[0].height == 1 and len(spec.classes) == len(spec.palette)


def test_the_readmes_own_data_example_is_a_valid_config() -> None:
    """README "Data": the example of a data set of one's own validates and names the lists it says."""
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = re.search(r"```yaml\n(datasets:\n  mine:\n.*?)```", readme, flags=re.DOTALL)
    assert block is not None, "README's own-data example"
    spec = dataset_spec(validate({"results": "results", **yaml.safe_load(block.group(1))}), "mine")
    assert [(fl.name, fl.labelled, fl.base) for fl in spec.frame_lists()] == [
        ("ground_labelled", True, "ground"), ("h05_all", False, ""), ("h05_gt", True, "h05")]


def test_names_the_config_admits_are_the_names_the_snakefile_matches() -> None:
    """One pattern per name, in three places: the Snakefile's wildcards, the schema and spec.STORE_NAME."""
    repo = Path(__file__).resolve().parents[1]
    wildcards = dict(re.findall(r'^\s*(dataset|frame_list)="([^"]+)",$', (repo / "Snakefile").read_text(),
                                flags=re.MULTILINE))
    schema = json.loads((repo / "g2a/schemas/config.schema.json").read_text())
    mapping = next(form for form in schema["$defs"]["frame_list"]["oneOf"] if form["type"] == "object")
    assert wildcards["frame_list"] == STORE_NAME == mapping["properties"]["name"]["pattern"].strip("^$")
    assert wildcards["dataset"] == schema["properties"]["datasets"]["propertyNames"]["pattern"].strip("^$")


def test_a_height_without_evaluation_frames_and_a_data_set_without_a_test_sequence(tmp_path: Path) -> None:
    """`eval: null` (own captures labelled only on the ground) and `test: null` (an overlay dropping it)."""
    config = fixture_config(tmp_path, "airsim", heights=(1, 2, 3))
    config["datasets"]["fixture"]["heights"][2]["eval"] = None
    config["datasets"]["fixture"]["test"] = None
    spec = dataset_spec(validate(config), "fixture")
    assert spec.flight[1].eval is None and spec.flight[0].eval is not None and spec.test is None
    assert [fl.name for fl in spec.frame_lists()] == ["car00", "uav02", "uav03"]  # uav03 still trains
