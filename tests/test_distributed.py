"""One stage trained by two processes with DistributedDataParallel (gloo on the CPU), launched by torchrun."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from fixtures import fixture_config, make_airsim_fixture, write_config

from g2a.cli import main
from g2a.models import load_checkpoint
from g2a.train.curve import read_curve

pytestmark = pytest.mark.slow
TESTS = Path(__file__).resolve().parent
# supervised (learnable: the fixture's images are their classes' colours plus noise), no random augmentation
SUPERVISED = {"unlabelled_loss": "none", "iterations": 20, "batch_labelled": 4, "lr": 0.1, "hflip": False,
              "color_jitter": [0.0, 0.0, 0.0], "checkpoint_every": 100}
MIXVIEW = {"iterations": 6, "batch_labelled": 4, "batch_unlabelled": 4, "checkpoint_every": 2,
           "processes": 2}


@pytest.fixture(scope="module")
def prepared(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """(config, frame-store folder) of a tiny AirSim-layout data set: heights 1-2 m, 8 frames of 24 x 40."""
    tmp = tmp_path_factory.mktemp("ddp")
    root = make_airsim_fixture(tmp / "airsim", heights=(1, 2), frames=8, size=(24, 40), with_test=False)
    config = fixture_config(root, "airsim", heights=(1, 2), resolution=(24, 40), results=tmp / "results")
    config["device"] = "cpu"
    path = write_config(tmp / "config.yaml", config)
    assert main(["prepare", "--config", str(path), "--dataset", "fixture", "--list", "car00", "--list", "uav02",
                 "--out", str(tmp / "frames")]) == 0
    return path, tmp / "frames"


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def _train_args(config: Path, frames: Path, out: Path, settings: dict, unlabelled: bool,
                threads: int = 2) -> list[str]:
    args = ["train", "--config", str(config), "--stage", "N2", "--labelled", str(frames / "car00.h5"),
            "--settings", json.dumps(settings), "--out", str(out), "--threads", str(threads), "--no-progress"]
    return args + (["--unlabelled", str(frames / "uav02.h5")] if unlabelled else [])


def _torchrun(script: list[str], args: list[str]) -> subprocess.CompletedProcess[str]:
    """Two processes on the CPU, one thread each (--threads 2 is shared by the two ranks)."""
    command = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node=2", "--master_addr=127.0.0.1",
               f"--master_port={_free_port()}", *script, *args]
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": os.pathsep.join(sys.path)}
    return subprocess.run(command, capture_output=True, text=True, timeout=300, env=env)


def _losses(curve: Path) -> list[float]:
    return [float(row["loss"]) for row in read_curve(curve)]  # past its provenance line


def _ok(result: subprocess.CompletedProcess[str]) -> str:
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout + result.stderr


@pytest.fixture(scope="module")
def ddp_mixview(prepared: tuple[Path, Path]) -> tuple[Path, str]:
    """An uninterrupted 2-process MixView stage: (checkpoint, its output)."""
    config, frames = prepared
    out = config.parent / "ddp" / "N2.pt"
    result = _torchrun(["-m", "g2a.cli"], _train_args(config, frames, out, MIXVIEW, unlabelled=True))
    return out, _ok(result)


def test_ddp_stage_writes_one_checkpoint_of_agreeing_ranks(ddp_mixview: tuple[Path, str]) -> None:
    out, output = ddp_mixview
    assert "2 ranks agree on the final weights" in output  # rank 0 checked every rank's weight digest
    assert output.count("wrote ") == 1  # only rank 0 writes
    state, provenance = load_checkpoint(out)
    assert json.loads(provenance["config_json"])["train"]["processes"] == 2
    assert provenance["precision"] == "fp32"
    assert all(torch.isfinite(v).all() for v in state.values() if v.dtype.is_floating_point)
    assert len(_losses(out.with_suffix(".curve.csv"))) == 1  # iteration 6 (one row per 10, plus the last)
    assert sorted(p.name for p in out.parent.iterdir()) == ["N2.curve.csv", "N2.pt"]  # state removed


def test_interrupted_ddp_stage_resumes_to_the_same_weights(prepared: tuple[Path, Path],
                                                          ddp_mixview: tuple[Path, str]) -> None:
    config, frames = prepared
    out = config.parent / "ddp_resumed" / "N2.pt"
    args = _train_args(config, frames, out, MIXVIEW, unlabelled=True)
    interrupted = _torchrun([str(TESTS / "torchrun_interrupted.py")], args)
    assert interrupted.returncode != 0 and not out.exists()
    assert (out.parent / f".{out.name}.state").is_file()
    output = _ok(_torchrun(["-m", "g2a.cli"], args))
    assert "resuming N2.pt from iteration 4" in output
    reference, resumed = load_checkpoint(ddp_mixview[0])[0], load_checkpoint(out)[0]
    assert all(torch.equal(reference[key], resumed[key]) for key in reference)


def test_ddp_learns_like_one_process_with_the_same_global_batch(prepared: tuple[Path, Path]) -> None:
    config, frames = prepared
    single, ddp = config.parent / "single" / "N2.pt", config.parent / "ddp_sup" / "N2.pt"
    assert main(_train_args(config, frames, single, SUPERVISED, unlabelled=False, threads=1)) == 0
    _ok(_torchrun(["-m", "g2a.cli"], _train_args(config, frames, ddp, {**SUPERVISED, "processes": 2},
                                                 unlabelled=False)))
    one, two = _losses(single.with_suffix(".curve.csv")), _losses(ddp.with_suffix(".curve.csv"))
    assert len(one) == len(two) == 2
    assert two[-1] < 0.9 * two[0] and one[-1] < 0.9 * one[0], (one, two)  # both learn (measured: -19, -21 %)
    # Not bitwise: each rank's BatchNorm normalises 2 of the 4 images, the ranks' dropout masks differ, and the
    # loss is the mean of the ranks' means. The same initial weights, batches and learning rate keep the
    # curves close: measured 0.8 % and 1.9 % apart, allowed 5 % (first 10 iterations) and 10 % (next 10).
    assert abs(two[0] - one[0]) < 0.05 * one[0], (one, two)
    assert abs(two[1] - one[1]) < 0.10 * one[1], (one, two)
