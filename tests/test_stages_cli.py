"""The method's stages through the CLI on a tiny data set: prepare -> train N1 -> pseudolabel -> train N2 -> eval."""

from __future__ import annotations

import csv
import json
import shutil
from functools import partial
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
import yaml
from fixtures import fixture_config, make_airs_fixture, make_airsim_fixture, write_config

from g2a.cli import main
from g2a.io import sha256_file
from g2a.models import load_checkpoint

TRAIN = {"iterations": 3, "batch_labelled": 2, "batch_unlabelled": 2, "checkpoint_every": 2}


def _config(tmp_path: Path, layout: str = "airsim", name: str = "fixture") -> Path:
    make = partial(make_airsim_fixture, public=True) if layout == "airsim" else make_airs_fixture
    root = make(tmp_path / layout, heights=(1, 2, 3), frames=4, size=(24, 40))  # AirSim as the public code reads it
    config = fixture_config(root, layout, resolution=(24, 40), results=tmp_path / "results", name=name)
    config["train"] = TRAIN
    config["device"] = "cpu"
    return write_config(tmp_path / "config.yaml", config)


def _run(*args: str) -> None:
    assert main([*args]) == 0


def _frames_and_ground_model(tmp_path: Path, **settings: object) -> tuple[list[str], Path, Path]:
    """Prepare the airsim fixture's frame stores and train N_1 on its ground frames: (CLI options, frames, N1)."""
    config = str(_config(tmp_path))
    frames = tmp_path / "frames"
    _run("prepare", "--config", config, "--dataset", "fixture", "--out", str(frames))
    common = ["--config", config, "--threads", "1", "--no-progress"]
    n1 = tmp_path / "N1.pt"
    _run("train", *common, "--stage", "N1", "--labelled", str(frames / "car00.h5"), "--settings",
         json.dumps({"unlabelled_loss": "none", **settings}), "--out", str(n1))
    return common, frames, n1


@pytest.mark.parametrize("layout", ["airsim", "airs"])
def test_stage_chain_through_the_cli(tmp_path: Path, layout: str, capsys: pytest.CaptureFixture[str]) -> None:
    config = str(_config(tmp_path, layout))
    frames = tmp_path / "frames"
    _run("prepare", "--config", config, "--dataset", "fixture", "--out", str(frames))
    ground = frames / ("car00.h5" if layout == "airsim" else "uav01_labeled.h5")
    uav02 = frames / "uav02.h5"
    n1, n2 = tmp_path / "N1.pt", tmp_path / "N2.pt"
    common = ["--config", config, "--threads", "1", "--no-progress"]
    _run("train", *common, "--stage", "N1", "--labelled", str(ground), "--settings",
         json.dumps({"unlabelled_loss": "none"}), "--out", str(n1))
    shard = tmp_path / "X2_by_N1.h5"
    _run("pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(uav02), "--height", "2",
         "--out", str(shard))
    with h5py.File(shard) as handle:
        assert handle["labels"].shape == (4, 24, 40) and handle["labels"].chunks == (1, 24, 40)
        assert handle.attrs["producer_checkpoint_sha256"] == sha256_file(n1) and handle.attrs["height"] == 2.0
    _run("train", *common, "--stage", "N2", "--labelled", str(ground), "--labelled", f"{uav02}={shard}",
         "--unlabelled", str(uav02), "--out", str(n2))
    _, provenance = load_checkpoint(n2)
    inputs = json.loads(provenance["inputs_json"])
    assert {str(uav02), str(shard), str(ground)} <= set(inputs)
    assert provenance["stage"] == "N2" and provenance["dataset"] == "fixture"
    trained_on = provenance["trained_on"]  # the same seed on another CPU is another run: say which one
    assert trained_on["device"] == "cpu" and trained_on["torch"] == torch.__version__ and trained_on["threads"] == 1
    assert isinstance(trained_on["cpu"], str) and trained_on["cpu"]  # "unknown" where the OS does not say

    eval_store = frames / ("uav02.h5" if layout == "airsim" else "uav02_test_gt.h5")
    out = tmp_path / "eval_N2.csv"
    _run("eval", *common, "--checkpoint", str(n2), "--target", f"uav02:2:{eval_store}", "--out", str(out))
    lines = out.read_text().splitlines()
    assert lines[0].startswith("# g2a provenance: ")
    recorded = json.loads(lines[0].removeprefix("# g2a provenance: "))
    assert json.loads(recorded["config_json"])["precision"] == "fp32"  # the CPU's, with or without eval.amp
    assert str(eval_store) in json.loads(recorded["inputs_json"]) and len(recorded["code_sha256"]) == 16
    rows = list(csv.DictReader(lines[1:]))
    assert rows[0]["sequence"] == "uav02" and 0.0 <= float(rows[0]["miou"]) <= 1.0
    assert "iou_Plant" in rows[0]
    capsys.readouterr()
    wrong = [f"uav02:two:{eval_store}", "uav02"] + ([f"uav02:2:{uav02}"] if layout == "airs" else [])  # unlabelled
    for target in wrong:
        assert main(["eval", *common, "--checkpoint", str(n2), "--target", target, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert ("no labels to evaluate" if target.endswith(".h5") and "two" not in target else
                "SEQUENCE:HEIGHT:STORE") in err and "Traceback" not in err
    assert list(csv.DictReader(out.read_text().splitlines()[1:])) == rows, "a refused eval keeps the CSV"

    _run("provenance", str(out))
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith(f"{out}  [eval")
    text = "\n".join(lines)
    for made_from in (n2, shard, n1, ground, uav02, eval_store):
        assert str(made_from) in text, made_from
    assert "raw data: " in text and "CHANGED" not in text and "trained_on=" in text


def test_shard_of_another_frame_store_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    shard = tmp_path / "X3_by_N1.h5"
    _run("pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(frames / "uav03.h5"), "--height", "3",
         "--out", str(shard))
    capsys.readouterr()
    status = main(["train", *common, "--stage", "N2", "--labelled", f"{frames / 'uav02.h5'}={shard}",
                   "--out", str(tmp_path / "N2.pt")])
    err = capsys.readouterr().err
    assert status == 2 and "X3_by_N1.h5" in err and "made from frame store" in err
    assert not (tmp_path / "N2.pt").exists()


def test_pseudolabel_labels_each_frames_with_its_height_and_out(tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """The workflow's form: X_i and the refreshed X_(i-1) by one checkpoint in one call, each --frames with its
    --height and --out; counts that do not pair up are refused before any shard is written."""
    from g2a.data.shard import read_label_shard

    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    outs = [tmp_path / "X3_by_N1.h5", tmp_path / "X2_by_N1.h5"]
    pairs = ["--frames", str(frames / "uav03.h5"), "--height", "3", "--out", str(outs[0]),
             "--frames", str(frames / "uav02.h5"), "--height", "2", "--out", str(outs[1])]
    capsys.readouterr()
    status = main(["pseudolabel", *common, "--checkpoint", str(n1), *pairs[:-2]])
    assert status == 2 and "give one --height and one --out for each --frames" in capsys.readouterr().err
    assert not any(out.exists() for out in outs)
    _run("pseudolabel", *common, "--checkpoint", str(n1), *pairs)
    heights = [float(read_label_shard(out).attrs["height"]) for out in outs]
    sizes = [len(read_label_shard(out).labels) for out in outs]
    from g2a.data.store import read_frame_store

    assert heights == [3.0, 2.0] and sizes == [len(read_frame_store(frames / f"uav0{h}.h5").images) for h in (3, 2)]


def test_checkpoint_of_another_dataset_is_refused_by_pseudolabel(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    config = str(_config(tmp_path))
    frames = tmp_path / "frames"
    _run("prepare", "--config", config, "--dataset", "fixture", "--out", str(frames))
    airs_dir = tmp_path / "other"
    airs_dir.mkdir()
    airs_config = str(_config(airs_dir, "airs", name="other"))
    airs_frames = airs_dir / "frames"
    _run("prepare", "--config", airs_config, "--dataset", "other", "--out", str(airs_frames))
    n1 = tmp_path / "N1_airs.pt"
    _run("train", "--config", airs_config, "--threads", "1", "--no-progress", "--stage", "N1", "--labelled",
         str(airs_frames / "uav01_labeled.h5"), "--settings", json.dumps({"unlabelled_loss": "none",
                                                                         "iterations": 1}), "--out", str(n1))
    capsys.readouterr()
    status = main(["pseudolabel", "--config", config, "--threads", "1", "--checkpoint", str(n1), "--frames",
                   str(frames / "uav02.h5"), "--height", "2", "--out", str(tmp_path / "X.h5")])
    err = capsys.readouterr().err
    assert status == 2 and "data set 'other' instead of 'fixture'" in err and "13 classes instead of 9" in err


def test_provenance_verify_recomputes_a_stores_content_hash(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    """A store whose pixels changed in place keeps its recorded hash: only --verify, which rehashes, sees it."""
    _, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    with h5py.File(frames / "car00.h5", "r+") as handle:
        handle["images"][0, 0, 0, 0] ^= 1
    capsys.readouterr()
    _run("provenance", str(n1))
    assert "CHANGED" not in capsys.readouterr().out
    _run("provenance", "--verify", str(n1))
    assert f"{frames / 'car00.h5'}  [CHANGED since" in capsys.readouterr().out


def test_provenance_of_a_damaged_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A truncated HDF5 file or a CSV whose provenance line is not JSON: exit 2, the file named, no traceback."""
    truncated = tmp_path / "store.h5"
    truncated.write_bytes(b"\x89HDF\r\n\x1a\n" + b"\0" * 40)
    bad_csv = tmp_path / "eval.csv"
    bad_csv.write_text("# g2a provenance: {not json\nmodel,miou\n")
    list_csv = tmp_path / "list.csv"  # JSON, but not an object
    list_csv.write_text("# g2a provenance: []\nmodel,miou\n")
    for path in (truncated, bad_csv, list_csv):
        capsys.readouterr()
        assert main(["provenance", str(path)]) == 2
        err = capsys.readouterr().err
        assert str(path) in err and "cannot read its provenance" in err and "Traceback" not in err


def test_provenance_flags_an_input_that_changed_since(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    shutil.copy(frames / "uav02.h5", frames / "car00.h5")  # the store is rebuilt from other images
    capsys.readouterr()
    _run("provenance", str(n1))
    assert f"{frames / 'car00.h5'}  [CHANGED since" in capsys.readouterr().out


def test_confidence_threshold_turns_only_unsure_pixels_into_ignore(tmp_path: Path) -> None:
    common, frames, n1 = _frames_and_ground_model(tmp_path)

    def labels(confidence: str | None) -> tuple[object, int]:
        out = tmp_path / f"X2_{confidence}.h5"
        extra = [] if confidence is None else ["--confidence", confidence]
        _run("pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(frames / "uav02.h5"),
             "--height", "2", "--out", str(out), *extra)
        with h5py.File(out) as handle:
            return handle["labels"][...], int(handle.attrs["ignore_index"])

    from g2a.data.store import read_frame_store
    from g2a.inference import model_from_checkpoint, predict_batches

    hard, ignore = labels(None)
    assert (hard != ignore).all()
    assert (labels("1.01")[0] == ignore).all()             # no softmax maximum is above 1
    model, _ = model_from_checkpoint(n1, torch.device("cpu"))
    images = read_frame_store(frames / "uav02.h5").images
    confidence = np.concatenate([top for _, top in predict_batches(model, images, 8, torch.device("cpu"),
                                                                   with_confidence=True)])
    threshold = float(np.median(confidence))               # half of the pixels are unsure, whatever N_1 learnt
    some, _ = labels(repr(threshold))
    clear = np.abs(confidence - threshold) > 1e-5          # another batch size may move the last float bits
    assert ((some == ignore) == (confidence < threshold))[clear].all()  # exactly the unsure pixels are ignored
    assert 0 < (some == ignore).mean() < 1
    kept = some != ignore
    assert (some[kept] == hard[kept]).all()                # a kept pixel keeps its hard label


def test_labelling_views_and_no_threshold_are_recorded_in_the_shard(tmp_path: Path) -> None:
    """`--confidence none` lifts the config's threshold (at 1.0, a briefly trained N_1 is sure of few pixels)."""
    common, frames, n1 = _frames_and_ground_model(tmp_path)
    config = Path(common[common.index("--config") + 1])
    write_config(config, {**yaml.safe_load(config.read_text()), "pseudolabel": {"confidence": 1.0}})

    def shard(name: str, *options: str) -> tuple[object, dict]:
        out = tmp_path / f"{name}.h5"
        _run("pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(frames / "uav02.h5"), "--height", "2",
             "--out", str(out), *options)
        with h5py.File(out) as handle:
            return handle["labels"][...], dict(handle.attrs)

    labels, attrs = shard("X2_config_threshold")
    assert (labels == int(attrs["ignore_index"])).mean() > 0.5
    labels, attrs = shard("X2_views", "--confidence", "none", "--scales", "1.0", "1.5", "--hflip")
    assert labels.shape == (4, 24, 40) and (labels < int(attrs["ignore_index"])).all()
    assert json.loads(attrs["config_json"]) == {"confidence": None, "scales": [1.0, 1.5], "hflip": True,
                                              "precision": "fp32"}


def test_nonpositive_labelling_scale_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    assert main(["pseudolabel", *common, "--checkpoint", str(n1), "--frames", str(frames / "uav02.h5"),
                 "--height", "2", "--out", str(tmp_path / "X2.h5"), "--scales", "1", "0"]) == 2
    assert "pseudolabel.scales must be positive factors, got [1.0, 0.0]" in capsys.readouterr().err
    assert not (tmp_path / "X2.h5").exists()


def test_train_refuses_what_it_cannot_run_with_a_fix_and_index_1_is_ground_only(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No checkpoint for a warm start, no unlabelled frames for MixView, --settings that is not an object: exit 2,
    one line naming the fix; `--index 1` applies N_1's own settings (supervised, from scratch) on a warm config."""
    config = _config(tmp_path)
    frames = tmp_path / "frames"
    _run("prepare", "--config", str(config), "--dataset", "fixture", "--out", str(frames))
    train = ["train", "--config", str(config), "--threads", "1", "--no-progress", "--stage", "N2", "--labelled",
             str(frames / "car00.h5"), "--out", str(tmp_path / "N.pt")]
    for settings, told in (({"init": "warm", "unlabelled_loss": "none"}, "pass --init"),
                           ({"unlabelled_loss": "mixview"}, "pass --unlabelled STORE")):
        capsys.readouterr()
        assert main([*train, "--settings", json.dumps(settings)]) == 2
        err = capsys.readouterr().err
        assert told in err and "Traceback" not in err
    for text in ("{lr: 1}", "[1]"):
        assert main([*train, "--settings", text]) == 2
        assert "--settings" in capsys.readouterr().err
    warm = yaml.safe_load(config.read_text())
    warm["train"] = {**TRAIN, "init": "warm", "unlabelled_loss": "mixview"}
    config.write_text(yaml.safe_dump(warm))
    assert main([*train, "--index", "1"]) == 0
    _, provenance = load_checkpoint(tmp_path / "N.pt")
    trained = json.loads(provenance["config_json"])["train"]
    assert trained["init"] == "scratch" and trained["unlabelled_loss"] == "none"


def test_a_weights_file_is_an_input_of_the_checkpoint(tmp_path: Path) -> None:
    """model.weights_file's bytes are recorded like any input, so `g2a provenance` sees it replaced."""
    from g2a.models import build_model

    config_path = _config(tmp_path)
    frames = tmp_path / "frames"
    _run("prepare", "--config", str(config_path), "--dataset", "fixture", "--out", str(frames))
    weights = tmp_path / "start.pth"
    torch.save(build_model(9).state_dict(), weights)
    config = yaml.safe_load(config_path.read_text())
    config["model"] = {**config.get("model", {}), "weights_file": str(weights)}
    config_path.write_text(yaml.safe_dump(config))
    n1 = tmp_path / "N1.pt"
    _run("train", "--config", str(config_path), "--threads", "1", "--no-progress", "--stage", "N1", "--index", "1",
         "--labelled", str(frames / "car00.h5"), "--out", str(n1))
    inputs = json.loads(load_checkpoint(n1)[1]["inputs_json"])
    assert inputs[str(weights)] == sha256_file(weights)
    from g2a.trace import trace

    lines = trace(n1)  # the weights file is a leaf of the trace: it holds no provenance to follow
    assert any(str(weights) in line and "no g2a record; unchanged" in line for line in lines)
    assert any(str(frames / "car00.h5") in line and "frame_store" in line for line in lines)


def test_a_warm_start_from_another_network_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """N_1 trained with one encoder, `model:` since changed: --init names the checkpoint and the difference."""
    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    config_path = Path(common[common.index("--config") + 1])
    config = yaml.safe_load(config_path.read_text())
    config["model"] = {**config.get("model", {}), "decoder_channels": 64}
    config_path.write_text(yaml.safe_dump(config))
    capsys.readouterr()
    assert main(["train", *common, "--stage", "N2", "--labelled", str(frames / "car00.h5"), "--init", str(n1),
                 "--settings", json.dumps({"init": "warm", "unlabelled_loss": "none"}),
                 "--out", str(tmp_path / "N2.pt")]) == 2
    err = capsys.readouterr().err
    assert str(n1) in err and "decoder_channels 256 (model: 64)" in err and "Traceback" not in err


def test_train_refuses_inputs_that_would_train_or_record_something_else(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`STORE=` (no shard: the store's true labels), --init on a scratch stage (weights recorded, never loaded),
    stores whose class count or data set the config no longer has: exit 2 before any iteration, file named."""
    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    config_path = Path(common[common.index("--config") + 1])
    out = tmp_path / "N2.pt"
    train = ["train", *common, "--stage", "N2", "--out", str(out),
             "--settings", json.dumps({"unlabelled_loss": "none"})]
    cases = [(["--labelled", f"{frames / 'uav02.h5'}="], "names no label shard"),
             (["--labelled", str(frames / "car00.h5"), "--init", str(n1)], "train.init is 'scratch'")]
    for extra, told in cases:
        capsys.readouterr()
        assert main([*train, *extra]) == 2
        err = capsys.readouterr().err
        assert told in err and "Traceback" not in err
    config = yaml.safe_load(config_path.read_text())
    def one_class_less(c: dict) -> None:
        c["datasets"]["fixture"]["classes"].pop()
        c["datasets"]["fixture"]["palette"].pop()

    def renamed(c: dict) -> None:
        c["datasets"]["renamed"] = c["datasets"].pop("fixture")

    for edit, told in ((one_class_less, "frame store has 9 classes, but"), (renamed, "which the config does not")):
        edited = json.loads(json.dumps(config))
        edit(edited)
        config_path.write_text(yaml.safe_dump(edited))
        capsys.readouterr()
        assert main([*train, "--labelled", str(frames / "car00.h5")]) == 2
        err = capsys.readouterr().err
        assert told in err and "car00.h5" in err and "Traceback" not in err
    assert not out.exists() and not list(tmp_path.glob(".N2.pt.state*"))


def test_a_checkpoint_this_g2a_cannot_rebuild_is_named_by_eval(tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A record naming a model option this g2a lacks, or weights that do not fit the network it names."""
    from g2a.models import save_checkpoint

    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    state, provenance = load_checkpoint(n1)
    recorded = json.loads(provenance["config_json"])
    foreign = {**provenance, "config_json": json.dumps({**recorded, "model": {**recorded["model"], "width": 2}})}
    missing = dict(state)
    missing.pop(next(k for k in missing if k.endswith(".weight")))  # (BatchNorm fills a num_batches_tracked in)
    for name, tensors, record, told in (("foreign.pt", state, foreign, "cannot build the network"),
                                        ("missing.pt", missing, provenance, "weights do not fit this network")):
        save_checkpoint(tmp_path / name, tensors, record)
        capsys.readouterr()
        assert main(["eval", *common, "--checkpoint", str(tmp_path / name), "--target",
                     f"uav02:2:{frames / 'uav02.h5'}", "--out", str(tmp_path / "e.csv")]) == 2
        err = capsys.readouterr().err
        assert told in err and name in err and "Traceback" not in err


def test_provenance_shows_a_damaged_input_and_goes_on(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An input store truncated since: a CHANGED line naming it unreadable, the rest of the trace, exit 0."""
    _, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    store = frames / "car00.h5"
    store.write_bytes(store.read_bytes()[:100])
    for verify in ([], ["--verify"]):
        capsys.readouterr()
        _run("provenance", *verify, str(n1))
        out = capsys.readouterr().out
        assert f"{store}  [CHANGED since: now unreadable (" in out and out.startswith(str(n1))


def test_eval_checks_every_target_before_it_predicts_any(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """An unlabelled last target, or config class names that differ from the checkpoint's: exit 2 before the
    first prediction (not after the earlier targets' work)."""
    import g2a.evaluate

    common, frames, n1 = _frames_and_ground_model(tmp_path, iterations=1)
    predicted = []
    monkeypatch.setattr(g2a.evaluate, "predict_batches", lambda *a, **k: predicted.append(a) or iter(()))
    unlabelled = tmp_path / "unlabelled.h5"
    from g2a.data.store import read_frame_store, write_frame_store_arrays

    store = read_frame_store(frames / "uav02.h5")
    write_frame_store_arrays(unlabelled, store.images, None, store.frames,
                             {**store.attrs, "labelled": False, "list": "unlabelled"})
    eval_ = ["eval", *common, "--checkpoint", str(n1), "--out", str(tmp_path / "e.csv"),
             "--target", f"uav02:2:{frames / 'uav02.h5'}"]
    assert main([*eval_, "--target", f"u:3:{unlabelled}"]) == 2
    assert "no labels to evaluate against" in capsys.readouterr().err
    config_path = Path(common[common.index("--config") + 1])
    config = yaml.safe_load(config_path.read_text())
    config["datasets"]["fixture"]["classes"][0] = "Tree"
    config_path.write_text(yaml.safe_dump(config))
    assert main(eval_) == 2
    err = capsys.readouterr().err
    assert str(n1) in err and "instead of ['Tree'," in err
    assert predicted == [] and not (tmp_path / "e.csv").exists()


@pytest.mark.parametrize(("argv", "threads"), [
    (["eval", "--checkpoint", "c.pt", "--target", "a:2:s.h5", "--out", "e.csv"], 2),
    (["eval", "--checkpoint", "c.pt", "--target", "a:2:s.h5", "--out", "e.csv", "--threads", "1"], 1),
    (["train", "--stage", "N2", "--labelled", "x.h5", "--out", "N2.pt"], 2),
])
def test_a_stage_command_without_threads_takes_its_rule_kinds_default(argv: list[str], threads: int) -> None:
    """What the workflow's rule of that kind would give it (the schema's threads.<kind>), not a number of its own."""
    import torch

    from g2a.cli import build_parser
    from g2a.commands.runtime import runtime

    before = torch.get_num_threads()
    try:
        assert runtime(build_parser().parse_args(argv), {"device": "cpu"}).type == "cpu"
        assert torch.get_num_threads() == threads
    finally:
        torch.set_num_threads(before)
