"""Fault and bad-input campaign (issue #6): every fault is detected clearly, and no output is lost or half-written.

- kills: SIGKILL of a `train_k` job, a `pseudolabel_k` job or the whole workflow at seeded random moments;
  after `--unlock` and a rerun every output equals an uninterrupted run's (checkpoints bitwise);
- stale and foreign inputs: a shard another checkpoint made, a frame store rebuilt from other images, a
  checkpoint of another class count;
- bad configs, rejected before any job starts with the key named;
- a full disk (a file size limit, and a small tmpfs where mounting is allowed) while writing a shard;
- checkpoints that are pickles with code in them.
The campaign's counts are printed at the end of the session (see conftest.py) and written to
<basetemp>/fault_campaign.json. G2A_FAULT_SEED and G2A_FAULT_KILLS change the seed and the kill points.
"""

from __future__ import annotations

import csv
import json
import os
import pickle
import random
import re
import resource
import shlex
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import h5py
import numpy as np
import pytest
import torch
import yaml
from fixtures import fixture_config, make_airsim_fixture, write_config
from PIL import Image
from workflow_helpers import base_config, snakemake, snakemake_command, snakemake_env
from workflow_helpers import write_config as write_workflow_config

from g2a.cli import main
from g2a.config import COMMON_ENCODERS, check_config, check_encoder, load_config, validate
from g2a.data.shard import read_label_shard
from g2a.errors import ConfigError, G2AError
from g2a.models import build_model, checkpoint_provenance, load_checkpoint, save_checkpoint
from g2a.train.curve import read_curve, untimed

COUNTS = {"kill points": 0, "kill points survived": 0, "bad inputs tried": 0, "bad inputs refused": 0,
          "outputs lost": 0, "final-name files sampled": 0, "half-written files seen": 0}


@pytest.fixture(scope="module", autouse=True)
def campaign_counts(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, int]]:
    """The campaign's counts, written to <basetemp>/fault_campaign.json when the module is done."""
    yield COUNTS
    (tmp_path_factory.getbasetemp() / "fault_campaign.json").write_text(json.dumps(COUNTS, indent=2))


def refused(status: int, err: str, *needles: str) -> None:
    """Count a bad input and assert g2a refused it (exit status 2) with a one-line message naming `needles`."""
    COUNTS["bad inputs tried"] += 1
    lines = [line for line in err.splitlines() if line.strip()]
    assert status == 2, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])
    COUNTS["bad inputs refused"] += 1


class Payload:
    """Unpickling this runs a shell command that creates `marker`."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {shlex.quote(str(self.marker))}",))


# --- a tiny data set prepared once, a ground model and a checkpoint of another class count -----------
TRAIN_ONE = json.dumps({"unlabelled_loss": "none", "iterations": 1})


class Tiny:
    def __init__(self, root: Path) -> None:
        self.root = root
        self.frames = root / "frames"
        self.config = root / "config.yaml"
        self.n1 = root / "N1.pt"
        self.n1_other = root / "N1_seed1.pt"
        self.foreign = root / "N1_13_classes.pt"
        self.shard = root / "X2_by_N1.h5"

    def common(self) -> list[str]:
        return ["--config", str(self.config), "--threads", "1", "--no-progress"]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory: pytest.TempPathFactory) -> Tiny:
    t = Tiny(tmp_path_factory.mktemp("tiny"))
    data = make_airsim_fixture(t.root / "airsim", heights=(1, 2, 3), frames=4, size=(24, 40))
    config = fixture_config(data, "airsim", resolution=(24, 40), results=t.root / "results")
    config.update(device="cpu", train={"iterations": 1, "batch_labelled": 2, "batch_unlabelled": 2})
    write_config(t.config, config)
    assert main(["prepare", "--config", str(t.config), "--dataset", "fixture", "--out", str(t.frames)]) == 0
    assert main(["train", *t.common(), "--stage", "N1", "--labelled", str(t.frames / "car00.h5"),
                 "--settings", TRAIN_ONE, "--out", str(t.n1)]) == 0
    assert main(["pseudolabel", *t.common(), "--checkpoint", str(t.n1), "--frames", str(t.frames / "uav02.h5"),
                 "--height", "2", "--out", str(t.shard)]) == 0
    state, provenance = load_checkpoint(t.n1)
    save_checkpoint(t.n1_other, state, {**provenance, "seed": 1})  # a valid checkpoint, other bytes
    classes = [f"c{k}" for k in range(13)]
    foreign = checkpoint_provenance(config={"model": {}}, inputs={}, seed=0, num_classes=13, classes=classes,
                                    dataset="fixture")
    save_checkpoint(t.foreign, build_model(13).state_dict(), foreign)
    return t


def run_cli(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str]:
    capsys.readouterr()
    status = main(list(args))
    return status, capsys.readouterr().err


# --- stale and foreign inputs --------------------------------------------------------------------------
def test_shard_made_by_another_checkpoint_is_refused(tiny: Tiny, tmp_path: Path, capsys) -> None:
    ground, uav02 = tiny.frames / "car00.h5", tiny.frames / "uav02.h5"
    args = [*tiny.common(), "--stage", "N2", "--labelled", str(ground), "--labelled", f"{uav02}={tiny.shard}",
            "--settings", TRAIN_ONE]
    out = tmp_path / "N2.pt"
    status, err = run_cli(capsys, "train", *args, "--producer", f"{tiny.shard}={tiny.n1_other}", "--out", str(out))
    refused(status, err, str(tiny.shard), "was made by checkpoint", str(tiny.n1_other), "Fix: delete")
    assert not out.exists()
    # the same shard with the checkpoint that made it trains (the check is not refusing everything)
    assert main(["train", *args, "--producer", f"{tiny.shard}={tiny.n1}", "--out", str(out)]) == 0
    assert load_checkpoint(out)[1]["stage"] == "N2"


def test_a_missing_shard_is_reported_as_not_found_with_the_job_that_makes_it(tiny: Tiny, tmp_path: Path,
                                                                            capsys) -> None:
    missing = tmp_path / "X2_by_N1.h5"
    status, err = run_cli(capsys, "train", *tiny.common(), "--stage", "N2", "--labelled",
                          str(tiny.frames / "car00.h5"), "--labelled", f"{tiny.frames / 'uav02.h5'}={missing}",
                          "--settings", TRAIN_ONE, "--out", str(tmp_path / "N2.pt"))
    refused(status, err, str(missing), "label shard not found", "g2a pseudolabel")
    assert "unreadable" not in err and not (tmp_path / "N2.pt").exists()


def test_frame_store_rebuilt_from_other_images_is_refused(tiny: Tiny, tmp_path: Path, capsys) -> None:
    data = tmp_path / "airsim"
    shutil.copytree(tiny.root / "airsim", data)
    image = data / "uav02" / "images" / "000001.png"
    pixels = np.asarray(Image.open(image)).copy()
    pixels[:8] = 255 - pixels[:8]
    Image.fromarray(pixels).save(image)  # one image of height 2 changed, then its store is rebuilt
    config = fixture_config(data, "airsim", resolution=(24, 40), results=tmp_path / "results")
    config["device"] = "cpu"
    write_config(tmp_path / "config.yaml", config)
    frames = tmp_path / "frames"
    assert main(["prepare", "--config", str(tmp_path / "config.yaml"), "--dataset", "fixture", "--list", "uav02",
                 "--out", str(frames)]) == 0
    out = tmp_path / "N2.pt"
    status, err = run_cli(capsys, "train", *tiny.common(), "--stage", "N2", "--labelled",
                          str(tiny.frames / "car00.h5"), "--labelled", f"{frames / 'uav02.h5'}={tiny.shard}",
                          "--producer", f"{tiny.shard}={tiny.n1}", "--settings", TRAIN_ONE, "--out", str(out))
    refused(status, err, str(tiny.shard), "made from frame store", "Fix: delete the shard")
    assert not out.exists()


@pytest.mark.parametrize("command", ["pseudolabel", "eval", "train --init"])
def test_checkpoint_of_another_class_count_is_refused(tiny: Tiny, tmp_path: Path, command: str, capsys) -> None:
    out = tmp_path / "out"
    if command == "pseudolabel":
        args = ["pseudolabel", *tiny.common(), "--checkpoint", str(tiny.foreign), "--frames",
                str(tiny.frames / "uav02.h5"), "--height", "2", "--out", str(out)]
    elif command == "eval":
        args = ["eval", *tiny.common(), "--checkpoint", str(tiny.foreign), "--target",
                f"uav02:2:{tiny.frames / 'uav02.h5'}", "--out", str(out)]
    else:
        args = ["train", *tiny.common(), "--stage", "N2", "--labelled", str(tiny.frames / "car00.h5"),
                "--init", str(tiny.foreign), "--settings", json.dumps({"unlabelled_loss": "none", "init": "warm",
                                                                       "iterations": 1}), "--out", str(out)]
    status, err = run_cli(capsys, *args)
    refused(status, err, str(tiny.foreign), "13 classes instead of 9", "Fix: delete this checkpoint")
    assert not out.exists()


# --- checkpoints that are not ours ---------------------------------------------------------------------
def evil_files(directory: Path) -> list[tuple[Path, Path]]:
    """(file, marker) pairs: a torch.save and a plain pickle whose unpickling would create the marker."""
    pairs = []
    for writer in ("torch", "pickle"):
        marker, path = directory / f"pwned_{writer}", directory / f"evil_{writer}.pt"
        content = {"g2a_format": "g2a-checkpoint/1", "state_dict": {"w": Payload(marker)}, "provenance_json": "{}"}
        if writer == "torch":
            torch.save(content, path)
        else:
            path.write_bytes(pickle.dumps(content, protocol=2))
        pairs.append((path, marker))
    return pairs


@pytest.mark.parametrize("use", ["pseudolabel --checkpoint", "eval --checkpoint", "model.weights_file"])
def test_pickle_with_code_is_refused_and_never_run(tiny: Tiny, tmp_path: Path, use: str, capsys) -> None:
    for path, marker in evil_files(tmp_path):
        out = tmp_path / f"out_{path.stem}"
        if use.startswith("pseudolabel"):
            args = ["pseudolabel", *tiny.common(), "--checkpoint", str(path), "--frames",
                    str(tiny.frames / "uav02.h5"), "--height", "2", "--out", str(out)]
        elif use.startswith("eval"):
            args = ["eval", *tiny.common(), "--checkpoint", str(path), "--target",
                    f"uav02:2:{tiny.frames / 'uav02.h5'}", "--out", str(out)]
        else:
            config = load_config(tiny.config)
            config["model"] = {"weights_file": str(path)}
            write_config(tmp_path / "config.yaml", config)
            args = ["train", "--config", str(tmp_path / "config.yaml"), "--threads", "1", "--no-progress",
                    "--stage", "N1", "--labelled", str(tiny.frames / "car00.h5"), "--settings", TRAIN_ONE,
                    "--out", str(out)]
        status, err = run_cli(capsys, *args)
        refused(status, err, str(path), "refusing to unpickle arbitrary objects")
        assert not marker.exists(), "the pickle's code ran"
        assert not out.exists()
    pickle.loads(pickle.dumps(Payload(tmp_path / "live")))  # the payload is real: unpickling it does run it
    assert (tmp_path / "live").exists()


# --- a full disk while writing a shard -----------------------------------------------------------------
def _no_tmp_left(directory: Path) -> None:
    assert not [p.name for p in directory.iterdir() if p.name.endswith(".tmp")]


def _limit_file_size(limit: int):
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit then fails with EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, resource.RLIM_INFINITY))
    return apply


def test_file_size_limit_while_writing_a_shard(tiny: Tiny, tmp_path: Path) -> None:
    out_dir = tmp_path / "shards"
    out_dir.mkdir()
    out, neighbour = out_dir / "X2_by_N1.h5", out_dir / "X3_by_N2.h5"
    previous = b"previous shard bytes"  # an older version under the final name, and another output beside it
    out.write_bytes(previous)
    shutil.copy(tiny.shard, neighbour)
    before = {p: p.read_bytes() for p in (out, neighbour)}
    limit = len(tiny.shard.read_bytes()) // 2  # the new shard is as big as tiny.shard: it cannot fit
    command = [sys.executable, "-m", "g2a.cli", "pseudolabel", *tiny.common(), "--checkpoint", str(tiny.n1),
               "--frames", str(tiny.frames / "uav02.h5"), "--height", "2", "--out", str(out)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, preexec_fn=_limit_file_size(limit),
                            env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    refused(result.returncode, result.stderr, str(out), "no space left on the device or file size limit", "Fix: free")
    lost = sum(p.read_bytes() != content for p, content in before.items())
    COUNTS["outputs lost"] += lost
    assert lost == 0
    _no_tmp_left(out_dir)


def test_file_size_limit_while_writing_a_frame_store(tiny: Tiny, tmp_path: Path) -> None:
    """A frame store, built in memory as a shard is, written past the file-size limit: one clear error, the
    older store under the final name kept and no temporary file left (prepare's own path, beside the shard's)."""
    out_dir = tmp_path / "frames"
    out_dir.mkdir()
    store = tiny.frames / "uav02.h5"
    out = out_dir / "uav02.h5"
    out.write_bytes(b"previous store bytes")
    limit = len(store.read_bytes()) // 2
    command = [sys.executable, "-m", "g2a.cli", "prepare", "--config", str(tiny.config), "--dataset", "fixture",
               "--list", "uav02", "--out", str(out_dir)]
    result = subprocess.run(command, capture_output=True, text=True, timeout=600, preexec_fn=_limit_file_size(limit),
                            env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    refused(result.returncode, result.stderr, str(out), "no space left on the device or file size limit", "Fix: free")
    assert out.read_bytes() == b"previous store bytes"
    _no_tmp_left(out_dir)


@pytest.fixture
def small_tmpfs(tmp_path: Path) -> Iterator[Path]:
    """A 256 KiB tmpfs (root only; skipped where mounting is not allowed)."""
    mount = tmp_path / "tmpfs"
    mount.mkdir()
    if os.geteuid() != 0 or shutil.which("mount") is None:
        pytest.skip("mounting a tmpfs needs root")
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(mount)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_disk_full_while_writing_a_shard(tiny: Tiny, small_tmpfs: Path, capsys) -> None:
    out, neighbour = small_tmpfs / "X2_by_N1.h5", small_tmpfs / "X3_by_N2.h5"
    shutil.copy(tiny.shard, out)
    shutil.copy(tiny.shard, neighbour)
    before = {p: p.read_bytes() for p in (out, neighbour)}
    # fill the rest of the disk
    with open(small_tmpfs / "filler", "wb", buffering=0) as filler, pytest.raises(OSError, match="No space left"):
        while True:
            filler.write(b"\0" * 1024)
    status, err = run_cli(capsys, "pseudolabel", *tiny.common(), "--checkpoint", str(tiny.n1), "--frames",
                          str(tiny.frames / "uav02.h5"), "--height", "2", "--out", str(out))
    refused(status, err, str(out), "no space left on the device", "previous version is untouched")
    lost = sum(p.read_bytes() != content for p, content in before.items())
    COUNTS["outputs lost"] += lost
    assert lost == 0
    _no_tmp_left(small_tmpfs)
    assert read_label_shard(out).labels.shape == (4, 24, 40)


# --- bad configs ---------------------------------------------------------------------------------------
def _datasets_with(**entry_changes) -> dict:
    config = base_config()
    config["datasets"]["synth"].update(entry_changes)
    return config["datasets"]


HEIGHTS_OUT_OF_ORDER = [{"height": 1, "sequence": "car00"}, {"height": 3, "sequence": "uav03"},
                        {"height": 2, "sequence": "uav02"}, {"height": 4, "sequence": "uav04"}]
BAD_CONFIGS = {  # name: (top-level changes, key the error must name, target)
    "unknown encoder": ({"model": {"encoder": "resnet19"}}, "model.encoder", None),
    "heights out of order": ({"datasets": _datasets_with(heights=HEIGHTS_OUT_OF_ORDER)}, "datasets.synth.heights",
                             None),
    "interval 0": ({"ablations": {"skip": {"interval": 0}}}, "ablations.skip.interval", None),
    "interval past the last height": ({"ablations": {"skip": {"interval": 4}}}, "ablations.skip.interval",
                                      "results/synth/ablations/skip/eval_N2.csv"),
    "negative lr": ({"train": {**base_config()["train"], "lr": -0.01}}, "train.lr", None),
    "reversed scale range": ({"variants": {"zoom": {"train": {"scale": [1.0, 0.5]}}}}, "variants.zoom.train.scale",
                             None),
    "misspelt threads kind": ({"threads": {"trian": 1}}, "trian", None),
    "N_1 given a MixView loss": ({"stages": {"1": {"iterations": 4, "unlabelled_loss": "mixview"}}},
                                 "stages.1.unlabelled_loss", None),
    "synthetic data outside data/<name>": ({"datasets": _datasets_with(root="data/elsewhere")},
                                          "datasets.synth.root", None),
    "unknown default data set": ({"default_datasets": ["nosuch"]}, "default_datasets", None),
    "a stage numbered 0": ({"stages": {"0": {"iterations": 4}}}, "stages.0", None),
    "a maximum height twice": ({"paper": {**base_config()["paper"], "adaptability_stages": [3, 3]}},
                               "paper.adaptability_stages", None),
    "a stage past every data set's heights": ({"stages": {"99": {"lr": 0.01}}}, "stages.99", None),
    "one sequence at two heights": ({"datasets": _datasets_with(heights=[
        {"height": 1, "sequence": "car00"}, {"height": 2, "sequence": "uav02"},
        {"height": 3, "sequence": "uav02"}])}, "datasets.synth.heights", None),
    "a class named twice": ({"datasets": _datasets_with(classes=["Plant", "Building", "Road", "Sky", "Car", "Ground",
                                                                 "Fence", "Pole", "Car"])}, "datasets.synth.classes",
                            None),
    "nothing labelled to evaluate": ({"datasets": _datasets_with(test=None, heights=[
        {"height": 1, "sequence": "car00", "eval": None}, {"height": 2, "sequence": "uav02", "eval": None}])},
        "datasets.synth: no labelled frames to evaluate", None),
    "data set folder missing": ({"default_datasets": ["airsim"]}, "data/airsim not found", None),
    "a seed of a variant's own": ({"variants": {"reseeded": {"train": {"seed": 3}}}}, "variants.reseeded.train.seed",
                                  None),
    "a ClassMix threshold for MixView": ({"variants": {"sure": {"train": {"confidence": 0.9}}}},
                                         "variants.sure.train.confidence", None),
}


# where Snakemake's own schema check names the key its way (instance['train']['lr']) before g2a's does
SNAKEMAKE_KEYS = {"negative lr": "instance['train']['lr']", "interval 0": "instance['ablations']['skip']['interval']",
                  "a maximum height twice": "instance['paper']['adaptability_stages']"}


@pytest.mark.parametrize("case", [c for c in BAD_CONFIGS if BAD_CONFIGS[c][2] is None and "missing" not in c])
def test_bad_config_is_rejected_by_load_config(tmp_path: Path, case: str, capsys) -> None:
    changes, key, _ = BAD_CONFIGS[case]
    path = write_config(tmp_path / "bad.yaml", base_config(**changes))
    status, err = run_cli(capsys, "train", "--config", str(path), "--stage", "N1", "--labelled", "x.h5",
                          "--out", str(tmp_path / "N1.pt"))
    refused(status, err, str(path), key)


def test_a_stage_keyed_by_a_bare_number_is_the_stage_of_that_number(tmp_path: Path) -> None:
    """YAML reads `stages: {3: ...}` with a number for a key; it overrides stage 3 as "3" does and is checked
    as "3" is; given both ways with different settings (two files), it is refused."""
    from g2a.workflow import stage_settings_dict

    path = tmp_path / "numbered.yaml"
    path.write_text(yaml.safe_dump(base_config(stages={"1": {"iterations": 4}, 3: {"lr": 0.01}})))
    config = load_config(path)
    assert stage_settings_dict(config, 3)["lr"] == 0.01 and stage_settings_dict(config, 1)["iterations"] == 4
    assert validate({**base_config(), "stages": {"3": {"lr": 0.01}, 3: {"lr": 0.01}}})["stages"] == {"3": {"lr": 0.01}}
    with pytest.raises(ConfigError, match=r"stages\.3: stage 3 is given twice.*Fix: write the key as \"3\""):
        validate({**base_config(), "stages": {"3": {"lr": 0.02}, 3: {"lr": 0.01}}})
    with pytest.raises(ConfigError, match=r"stages\.3\.batch_unlabelled must be at least 1"):
        validate({**base_config(), "stages": {3: {"batch_unlabelled": 0}}})
    with pytest.raises(ConfigError, match=r"stages\.1\.init"):
        validate({**base_config(), "stages": {1: {"init": "warm"}}})
    with pytest.raises(ConfigError, match=r"stages\.03: .*no leading zero"):
        validate({**base_config(), "stages": {"03": {"lr": 0.01}}})


@pytest.mark.slow
def test_the_workflow_trains_a_stage_keyed_by_a_bare_number_with_its_override(tmp_path: Path) -> None:
    """An overlay's bare `3:` trains stage 3 with its settings; a bare `1:` beside config.yaml's "1" (which
    Snakemake keeps as a second key) is refused before any job, naming the fix."""
    (tmp_path / "test.yaml").write_text(yaml.safe_dump(base_config(stages={"1": {"iterations": 4}, 3: {"lr": 0.01}})))
    result = snakemake(tmp_path, "results/synth/ours/N3.pt", "-n", "-p")
    settings = re.search(r"--stage N3 .*--settings '(\{.*?\})'", result.stdout)
    assert settings and json.loads(settings.group(1))["lr"] == 0.01, result.stdout[-3000:]
    (tmp_path / "test.yaml").write_text(yaml.safe_dump(base_config(stages={1: {"iterations": 6}})))
    result = snakemake(tmp_path, "results/synth/ours/N1.pt", "-n", check=False)
    assert result.returncode != 0 and 'write the key as "1"' in result.stdout + result.stderr


def test_each_train_section_is_checked_as_the_jobs_it_configures_would_build_it() -> None:
    """N_1 trains supervised, so it reads no unlabelled batch: one given it is refused as doing nothing (unless
    a variant's loss at that stage would read it); a later stage and a baseline are refused by key."""
    base = base_config()
    with pytest.raises(ConfigError, match=r"stages\.1\.batch_unlabelled: only a stage with an unlabelled loss"):
        check_config({**base, "stages": {"1": {"batch_unlabelled": 2}}})
    # a stage's setting that only a variant's stages read, and a variant's that only some of its stages read
    check_config({**base, "stages": {"3": {"ema_decay": 0.995}},
                  "variants": {"ema_teacher": {"train": {"mixview_teacher": "ema"}}}})
    check_config({**base, "train": {**base["train"], "unlabelled_loss": "classmix"},
                  "stages": {"3": {"unlabelled_loss": "mixview"}},
                  "variants": {"sure": {"train": {"confidence": 0.9}}}})
    with pytest.raises(ConfigError, match=r"stages\.3\.ema_decay: only an EMA teacher reads it"):
        check_config({**base, "variants": {}, "stages": {3: {"ema_decay": 0.995}}})  # 3: as 3 in YAML
    with pytest.raises(ConfigError, match=r"stages\.3\.batch_unlabelled must be at least 1"):
        check_config({**base, "stages": {"3": {"batch_unlabelled": 0}}})
    with pytest.raises(ConfigError, match=r"baselines\.train\.lr must be positive"):
        check_config({**base, "baselines": {**base.get("baselines", {}), "train": {"lr": 0}}})
    # a baseline's own section is named by its key; a stage's override with a chain's own `train:` by both
    with pytest.raises(ConfigError, match=r"baselines\.classmix\.batch_unlabelled must be at least 1"):
        check_config({**base, "baselines": {**base.get("baselines", {}), "classmix": {"batch_unlabelled": 0}}})
    one_image = {**base, "stages": {**base.get("stages", {}), "4": {"batch_labelled": 1}},
                 "ablations": {"plain": {"train": {"unlabelled_loss": "none"}}}}
    with pytest.raises(ConfigError, match=r"ablations\.plain\.train\.batch_labelled is 1 and no unlabelled batch.*"
                                          r"\(at stage 4, with stages\.4\)"):
        check_config(one_image)
    check_config({**one_image, "ablations": {}})  # the main chain's stage 4 has its unlabelled batch


def test_a_synthetic_test_list_with_no_test_frames_is_refused_and_a_numbered_gpu_accepted() -> None:
    """test_frames: 0 renders no test list for the data set's test: to prepare; device cuda:1 is what
    resolve_device's own messages offer."""
    base = base_config()
    synth = {**base["datasets"]["synth"]["synth"], "test_frames": 0}
    with pytest.raises(ConfigError, match=r"key datasets\.synth\.synth\.test_frames is 0, so no test sequence"):
        check_config({**base, "datasets": _datasets_with(synth=synth)})
    check_config({**base, "datasets": _datasets_with(synth=synth, test=None)})
    assert validate({**base_config(), "device": "cuda:1"})["device"] == "cuda:1"
    with pytest.raises(ConfigError, match="invalid config key device"):
        validate({**base_config(), "device": "gpu"})


def test_synth_refuses_the_root_of_a_data_set_of_its_own(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = base_config()
    config["datasets"]["mine"] = {**config["datasets"]["synth"], "root": str(tmp_path / "mine")}
    del config["datasets"]["mine"]["synth"]
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    status = main(["synth", "--config", str(path), "--dataset", "mine", "--force"])
    refused(status, capsys.readouterr().err, "'mine' has no synth: block", "--root")
    assert not (tmp_path / "mine").exists()
    status = main(["synth", "--config", str(path), "--test-frames", "0", "--root", str(tmp_path / "out")])
    refused(status, capsys.readouterr().err, "synth.test_frames is 0, so no test sequence", "test: null")
    assert not (tmp_path / "out").exists()


def test_settings_the_method_fixes_are_refused_by_key() -> None:
    """N_1's loss and start and a baseline's are the method's: giving them would do nothing (or fail later)."""
    base = base_config()
    for changes, key in (({"stages": {"1": {"init": "warm"}}}, "stages.1.init"),
                         ({"baselines": {"classmix": {"unlabelled_loss": "none"}}},
                          "baselines.classmix.unlabelled_loss"),
                         ({"baselines": {"train": {"init": "warm"}}}, "baselines.train.init")):
        with pytest.raises(ConfigError, match=re.escape(key)):
            check_config({**base, **changes})
    check_config({**base, "stages": {"1": {"iterations": 8}}, "baselines": {"oracle": {"init": "scratch"}}})


def test_every_common_encoder_is_known_to_smp_or_timm() -> None:
    from g2a.models.build import _check_encoder

    for name in COMMON_ENCODERS:
        _check_encoder(name)
    with pytest.raises(ConfigError, match="model.encoder"):
        check_encoder("tu-nosuchnet")


@pytest.mark.slow
@pytest.mark.parametrize("case", list(BAD_CONFIGS))
def test_bad_config_is_rejected_before_any_job_starts(tmp_path: Path, case: str) -> None:
    changes, key, target = BAD_CONFIGS[case]
    key = SNAKEMAKE_KEYS.get(case, key)
    write_workflow_config(tmp_path, **changes)
    result = snakemake(tmp_path, *([target] if target else []), check=False)
    text = result.stdout + result.stderr
    COUNTS["bad inputs tried"] += 1
    assert result.returncode != 0 and key in text, text[-3000:]
    assert not list(tmp_path.glob("results/*/logs")) and not (tmp_path / "data").exists(), "a job ran"
    COUNTS["bad inputs refused"] += 1


@pytest.mark.slow
def test_a_missing_frame_list_stops_the_workflow_and_keeps_the_store_made_from_it(tmp_path: Path) -> None:
    """A frame list's CSV gone (a purged scratch folder, a renamed file) is an error before any job, naming it:
    snakemake must not rerun `prepare` for the shrunken input list, which would delete the store first."""
    data = make_airsim_fixture(tmp_path / "mine", heights=(1, 2, 3), frames=2, size=(24, 40))
    entry = fixture_config(data, "airsim", heights=(1, 2, 3), resolution=(24, 40))["datasets"]["fixture"]
    write_workflow_config(tmp_path, datasets={"mine": entry})
    store = tmp_path / "results/mine/frames/uav02.h5"
    snakemake(tmp_path, str(store.relative_to(tmp_path)))
    made = store.stat().st_mtime_ns
    (data / "uav02.csv").unlink()
    result = snakemake(tmp_path, str(store.relative_to(tmp_path)), check=False)
    text = result.stdout + result.stderr
    assert result.returncode != 0 and f"{data / 'uav02.csv'}" in text and "not found" in text, text[-3000:]
    assert store.is_file() and store.stat().st_mtime_ns == made, "the finished frame store was touched"


@pytest.mark.slow
def test_a_label_edited_in_place_re_prepares_its_store_alone(tmp_path: Path) -> None:
    """The list's CSV unchanged, one label file it names rewritten with another class: that store is stale, so
    its `prepare` job (and what reads it, the data summary too) reruns and the other stores stay; a listed image
    gone stops the planning, naming it, with the finished store kept."""
    data = make_airsim_fixture(tmp_path / "mine", heights=(1, 2, 3), frames=2, size=(24, 40))
    entry = fixture_config(data, "airsim", heights=(1, 2, 3), resolution=(24, 40))["datasets"]["fixture"]
    write_workflow_config(tmp_path, datasets={"mine": entry})
    stores = {name: tmp_path / f"results/mine/frames/{name}.h5" for name in ("car00", "uav02", "uav03")}
    targets = [str(store.relative_to(tmp_path)) for store in stores.values()] + ["results/mine/inspect/summary.json"]
    snakemake(tmp_path, *targets)
    assert "Nothing to be done" in snakemake(tmp_path, "-n", *targets).stdout
    label = data / "uav02/semantic/000000.png"
    pixels = np.array(Image.open(label))
    pixels[0, 0] = (pixels[0, 0] + 1) % 9
    Image.fromarray(pixels).save(label)
    planned = snakemake(tmp_path, "-n", *targets).stdout
    assert re.findall(r"frame_list=(\w+)", planned) == ["uav02"], planned[-3000:]
    assert sorted(re.findall(r"^rule (\w+):", planned, re.M)) == ["inspect", "prepare"], planned[-3000:]
    made = stores["uav03"].stat().st_mtime_ns
    (data / "uav03/images/000001.png").unlink()
    result = snakemake(tmp_path, *targets, check=False)
    text = result.stdout + result.stderr
    assert result.returncode != 0 and "uav03/images/000001.png" in text, text[-3000:]
    assert stores["uav03"].stat().st_mtime_ns == made, "the finished frame store was touched"


# --- the kill campaign ---------------------------------------------------------------------------------
CHAIN_TARGET = "results/synth/eval_N3.csv"
CHAIN = "results/synth/ours"
CHECKPOINTS = [f"{CHAIN}/N{i}.pt" for i in (1, 2, 3)]
CURVES = [f"{CHAIN}/N{i}.curve.csv" for i in (1, 2, 3)]
SHARDS = [f"{CHAIN}/shards/{name}.h5" for name in ("X2_by_N1", "X2_by_N2", "X3_by_N2")]
EVALS = [CHAIN_TARGET]
FINAL = CHECKPOINTS + CURVES + SHARDS + EVALS
FRAMES_PER_HEIGHT, TEST_FRAMES = 4, 2
RULES = {"train": CHECKPOINTS, "pseudolabel": SHARDS[:1] + SHARDS[2:]}


def campaign_config() -> dict:
    """3 heights, 4 frames each; N_1 gets 4 iterations too (config.yaml's stages.1 is merged in otherwise)."""
    config = base_config(stages={"1": {"iterations": 4}})
    synth = config["datasets"]["synth"]
    synth["heights"] = synth["heights"][:3]
    synth["synth"].update(frames_per_height=FRAMES_PER_HEIGHT, test_frames=TEST_FRAMES)
    return config


def complete(path: Path) -> bool:
    """True if the output under its final name is whole; FileNotFoundError if it vanished meanwhile."""
    try:
        if path.suffix == ".pt":
            load_checkpoint(path)
        elif path.suffix == ".h5":
            return read_label_shard(path).labels.shape[0] == FRAMES_PER_HEIGHT
        elif path.name.startswith("eval_"):
            return len(list(csv.DictReader(path.read_text().splitlines()[1:]))) == 2 + 1
        else:  # a training curve: rows, each with every column (a half-written row has cells missing)
            rows = read_curve(path)
            return bool(rows) and all(None not in row and None not in row.values() for row in rows)
    except G2AError:
        if not path.exists():
            raise FileNotFoundError(path) from None
        return False
    return True


class Watcher(threading.Thread):
    """Samples the final outputs every 50 ms: each new version must already be complete."""

    def __init__(self, workdir: Path) -> None:
        super().__init__(daemon=True)
        self.workdir, self.stop, self.seen, self.partial = workdir, threading.Event(), {}, []

    def run(self) -> None:
        while not self.stop.wait(0.05):
            for rel in FINAL:
                path = self.workdir / rel
                try:
                    stat = path.stat()
                    version = (stat.st_ino, stat.st_size, stat.st_mtime_ns)
                    if self.seen.get(rel) == version:
                        continue
                    COUNTS["final-name files sampled"] += 1
                    if not complete(path):
                        self.partial.append(rel)
                        COUNTS["half-written files seen"] += 1
                    self.seen[rel] = version
                except (FileNotFoundError, OSError):
                    continue


def compare_outputs(workdir: Path, reference: dict[str, object], present_only: bool) -> list[str]:
    """Final outputs that differ from the reference run's (checkpoints bitwise, CSV metrics, shard labels)."""
    differing = []
    for rel in FINAL:
        path = workdir / rel
        if not path.exists():
            if not present_only:
                differing.append(f"{rel} missing")
            continue
        if read_output(path) != reference[rel]:
            differing.append(f"{rel} differs")
    return differing


def read_output(path: Path) -> object:
    if path.suffix == ".pt":
        return path.read_bytes()
    if path.suffix == ".h5":
        with h5py.File(path, "r") as handle:
            return handle["labels"][...].tobytes(), handle.attrs["producer_checkpoint_sha256"]
    return untimed(read_curve(path))  # timing varies


def reference_seconds(workdir: Path) -> dict[str, float]:
    """Wall seconds of each chain job in the reference run (its benchmark files)."""
    seconds = {}
    for tsv in (workdir / "results/synth/benchmarks/ours").glob("*.tsv"):
        seconds[tsv.stem] = float(tsv.read_text().splitlines()[1].split("\t")[0])
    return seconds


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The 3-height chain, run once without interruption."""
    workdir = tmp_path_factory.mktemp("reference")
    write_workflow_config(workdir, campaign_config())
    snakemake(workdir, CHAIN_TARGET)
    return workdir


def g2a_jobs(workdir: Path, kind: str | None) -> list[tuple[int, str]]:
    """(pid, stage) of the running `g2a <kind>` job processes of this workdir (any kind for None)."""
    jobs = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            argv = (entry / "cmdline").read_bytes().split(b"\0")
            cwd = os.readlink(entry / "cwd")
        except OSError:
            continue
        words = [w.decode(errors="replace") for w in argv if w]
        at = next((k for k, w in enumerate(words[:3]) if w.endswith("/g2a") or w == "g2a"), None)
        if at is None or len(words) <= at + 1 or cwd != str(workdir):
            continue
        if words[at + 1] in ("train", "pseudolabel", "eval") and (kind is None or words[at + 1] == kind):
            stage = next((words[k + 1] for k, w in enumerate(words[:-1]) if w in ("--stage", "--out")), "?")
            jobs.append((int(entry.name), stage))
    return jobs


def pending(workdir: Path) -> dict[str, list[str]]:
    return {kind: [rel for rel in outputs if not (workdir / rel).exists()] for kind, outputs in RULES.items()}


def gone(workdir: Path, timeout: float = 10.0) -> bool:
    """True once no g2a job of this workdir is left running (a killed workflow leaves no orphan writer)."""
    deadline = time.monotonic() + timeout
    while g2a_jobs(workdir, None):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.1)
    return True


def kill_point(workdir: Path, process: subprocess.Popen, victim: str, fraction: float,
               seconds: dict[str, float]) -> str:
    """Kill a `g2a <victim>` job (or the whole workflow) `fraction` into its typical run time; '' if none ran."""
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and process.poll() is None:
        jobs = g2a_jobs(workdir, None if victim == "workflow" else victim)
        if jobs:
            break
        time.sleep(0.05)
    else:
        return ""
    if victim == "workflow":  # a moment in the running job or soon after it (a job's typical time)
        delay = fraction * seconds.get("train_2", 20.0)
        time.sleep(delay)
        if process.poll() is not None:
            return ""
        os.killpg(process.pid, signal.SIGKILL)
        return f"workflow {delay:.1f} s after {', '.join(stage for _, stage in jobs)} started"
    pid, stage = jobs[0]
    delay = fraction * seconds.get(f"{victim}_2", 15.0)
    time.sleep(delay)
    if (pid, stage) not in g2a_jobs(workdir, victim):
        return ""
    os.kill(pid, signal.SIGKILL)
    return f"{victim} {Path(stage).name} {delay:.1f} s after it started"


def start(workdir: Path) -> subprocess.Popen:
    return subprocess.Popen(snakemake_command(workdir, CHAIN_TARGET), cwd=workdir, env=snakemake_env(),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)


@pytest.mark.slow
def test_kill_campaign_loses_and_corrupts_nothing(reference_run: Path, tmp_path: Path) -> None:
    seed, kills = int(os.environ.get("G2A_FAULT_SEED", "6")), int(os.environ.get("G2A_FAULT_KILLS", "10"))
    assert kills >= 3, "G2A_FAULT_KILLS below 3 cannot kill each kind of victim (train, pseudolabel, workflow)"
    rng = random.Random(seed)
    victims = ["train", "pseudolabel", "workflow"] * (kills // 3 + 1)
    rng.shuffle(victims)  # every kind of victim, in a seeded order; each at a seeded moment
    reference = {rel: read_output(reference_run / rel) for rel in FINAL}
    seconds = reference_seconds(reference_run)
    workdir = tmp_path / "campaign"
    shutil.copytree(reference_run, workdir, symlinks=True)  # data and frame stores as they are (mtimes kept)
    shutil.rmtree(workdir / CHAIN)
    shutil.rmtree(workdir / "results/synth/.state", ignore_errors=True)
    (workdir / CHAIN_TARGET).unlink()
    watcher = Watcher(workdir)
    watcher.start()
    log, locked = [], False
    process = start(workdir)
    try:
        while COUNTS["kill points"] < kills:
            if process.poll() is not None:  # the attempt ended (a job was killed, or the chain is done): rerun
                if (workdir / CHAIN_TARGET).exists():  # done early: redo everything after N_1
                    for rel in FINAL:
                        if "N1." not in rel:
                            (workdir / rel).unlink(missing_ok=True)
                if locked:
                    snakemake(workdir, "--unlock")
                process, locked = start(workdir), False
                continue
            todo, hit = pending(workdir), {what.split()[0] for what in log}
            first_time = [kind for kind in ("pseudolabel", "train") if kind not in hit and todo[kind]]
            victim = first_time[0] if first_time else victims[COUNTS["kill points"]]  # each kind at least once
            if victim != "workflow" and not todo[victim]:
                victim = "workflow"
            what = kill_point(workdir, process, victim, rng.random(), seconds)
            if not what:
                continue
            process.wait(timeout=600)
            locked = victim == "workflow"
            COUNTS["kill points"] += 1
            assert gone(workdir), f"a g2a job outlived the kill of {what}"
            differing = compare_outputs(workdir, reference, present_only=True)
            assert not differing, f"after killing {what}: {differing}"
            assert not watcher.partial, f"half-written under a final name: {watcher.partial}"
            COUNTS["kill points survived"] += 1
            log.append(what)
        process.wait(timeout=600)
        if locked:
            snakemake(workdir, "--unlock")
        snakemake(workdir, CHAIN_TARGET)  # the profile sets --rerun-incomplete
        time.sleep(0.5)  # the watcher's next samples see the last outputs written
    finally:
        watcher_ran = watcher.is_alive()  # a watcher thread that died would see no half-written file
        watcher.stop.set()
        watcher.join()
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()
    print("\n".join(f"kill point {k + 1}: {what}" for k, what in enumerate(log)))
    lost = compare_outputs(workdir, reference, present_only=False)
    COUNTS["outputs lost"] += len(lost)
    assert not lost, lost
    assert not watcher.partial and watcher_ran
    assert set(watcher.seen) == set(FINAL), f"the watcher never sampled {sorted(set(FINAL) - set(watcher.seen))}"
    assert {what.split()[0] for what in log} == {"train", "pseudolabel", "workflow"}
    assert not list((workdir / "results/synth/.state").rglob("*.state")), "no training state is left over"


UNDER_A_FILE = "cannot write it: {file} is a file, not a folder"
A_DIRECTORY = "is a directory, not a file to write"


@pytest.mark.parametrize(("command", "named", "message"), [
    (["plot", "--eval", "A=e.csv", "--plot", "{file}/p.png", "--table", "t.csv"], "{file}/p.png", UNDER_A_FILE),
    (["eval-shards", "--dataset", "synth", "--shard", "s.h5", "--out", "{dir}"], "{dir}", A_DIRECTORY),
    (["train", "--stage", "N1", "--labelled", "x.h5", "--out", "{dir}"], "{dir}", A_DIRECTORY),
    (["pseudolabel", "--checkpoint", "c.pt", "--frames", "f.h5", "--height", "2", "--out", "{file}/X2.h5"],
     "{file}/X2.h5", UNDER_A_FILE),
    (["paper", "index", "--section", "A=e.csv", "--markdown", "{file}/index.md"], "{file}/index.md", UNDER_A_FILE),
    (["prepare", "--dataset", "synth", "--out", "{file}"], "{file}", "is a file, not a folder for the outputs"),
    (["archive", "--to", "{file}"], "{file}", "is a file, not a folder for the outputs"),
])
def test_an_output_path_that_cannot_be_written_is_refused_before_any_work(
        tmp_path: Path, command: list[str], named: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    """A directory where a file goes, or a path under a file: one line naming it, before the command reads any
    input (the inputs named here do not exist), so no training or labelling is lost at its end."""
    (tmp_path / "afile").write_text("not a folder")
    (tmp_path / "adir").mkdir()
    paths = {"file": tmp_path / "afile", "dir": tmp_path / "adir"}
    status, err = run_cli(capsys, *[a.format(**paths) for a in command])
    assert status == 2 and "Traceback" not in err and "Fix:" in err, err
    assert f": error: {named.format(**paths)}: {message.format(**paths)}. Fix: " in err, err


def test_a_store_that_is_not_hdf5_is_named_where_its_hash_is_read(tmp_path: Path) -> None:
    """A figure's record hashes its inputs: a .h5 input that is text is a DataError naming it, not h5py's."""
    from g2a.trace import current_hash

    fake = tmp_path / "frames.h5"
    fake.write_text("not HDF5")
    with pytest.raises(G2AError, match=r"frames\.h5: not a readable HDF5 file"):
        current_hash(fake)


def test_a_config_that_is_not_yaml_or_not_a_mapping_is_one_line_with_where_and_the_fix(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    broken = tmp_path / "broken.yaml"
    broken.write_text("train: {lr: 0.05\nstages: 3\n")
    status, err = run_cli(capsys, "synth", "--config", str(broken))
    assert status == 2 and err.count("\n") == 1 and f"{broken}: not valid YAML at line 2" in err and "Fix:" in err
    listed = tmp_path / "list.yaml"
    listed.write_text("- a\n- b\n")
    status, err = run_cli(capsys, "synth", "--config", str(listed))
    assert status == 2 and f"{listed}: the config must be a mapping" in err and "Fix:" in err
    status, err = run_cli(capsys, "provenance", str(tmp_path))
    assert status == 2 and f"{tmp_path}: is a directory" in err and "Fix:" in err
