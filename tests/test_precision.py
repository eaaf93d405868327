"""Mixed precision: accepted everywhere, used on CUDA only; the fp16 GradScaler resumes with its state."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest
import torch
from test_train import MODEL, SETTINGS, _data, _job

from g2a import device as device_module
from g2a.device import Precision, resolve_precision
from g2a.errors import ConfigError
from g2a.models import load_checkpoint
from g2a.train import stage as stage_module
from g2a.train.settings import StageSettings, stage_settings
from g2a.train.stage import train_stage

CPU = torch.device("cpu")


def test_amp_is_ignored_on_the_cpu_with_one_warning(caplog: pytest.LogCaptureFixture) -> None:
    assert resolve_precision(None, CPU) == Precision(None, "cpu")
    with caplog.at_level(logging.WARNING, logger="g2a.device"):
        precision = resolve_precision("bf16", CPU)
    assert precision.mode is None and precision.label == "fp32" and precision.grad_scaler() is None
    assert [r.getMessage() for r in caplog.records] == [
        "train.amp: bf16 ignored on cpu (mixed precision is used on CUDA only); computing in fp32"]


def test_amp_modes_on_an_amp_device() -> None:
    cuda = torch.device("cuda")  # resolve_precision only reads the device type: no GPU needed
    assert resolve_precision("fp16", cuda) == Precision("fp16", "cuda")
    with pytest.raises(ConfigError, match="train.amp is 'fp8'"):
        resolve_precision("fp8", cuda)
    with pytest.raises(ConfigError, match="train.amp is 'fp8'"):
        stage_settings({"amp": "fp8"})


def test_batches_must_split_evenly_over_the_processes() -> None:
    assert stage_settings({"processes": 2, "batch_labelled": 4, "batch_unlabelled": 2}).processes == 2
    with pytest.raises(ConfigError, match=r"train.batch_unlabelled \(3\) is not a multiple of train.processes"):
        stage_settings({"processes": 2, "batch_labelled": 4, "batch_unlabelled": 3})
    assert stage_settings({"processes": 2, "batch_labelled": 4, "batch_unlabelled": 3,
                           "unlabelled_loss": "none"}).processes == 2


def test_one_process_refuses_a_stage_configured_for_two(tmp_path: Path) -> None:
    settings = StageSettings(**{**SETTINGS, "iterations": 1, "processes": 2})
    with pytest.raises(ConfigError, match="train.processes is 2 but 1 process"):
        train_stage(_data(), settings, MODEL, _job(tmp_path, "n"), CPU)


def test_amp_on_the_cpu_gives_bitwise_the_fp32_weights(tmp_path: Path) -> None:
    torch.set_num_threads(1)
    fp32 = train_stage(_data(), StageSettings(**SETTINGS), MODEL, _job(tmp_path, "fp32"), CPU)
    bf16 = train_stage(_data(), StageSettings(**SETTINGS, amp="bf16"), MODEL, _job(tmp_path, "bf16"), CPU)
    (a, meta_a), (b, meta_b) = load_checkpoint(fp32), load_checkpoint(bf16)
    assert all(torch.equal(a[key], b[key]) for key in a)
    assert meta_a["precision"] == meta_b["precision"] == "fp32"


class _ScaledFp32(Precision):
    """fp32 arithmetic through the fp16 code path: a CPU GradScaler whose scale doubles every step."""

    made: list[torch.amp.GradScaler] = []

    def grad_scaler(self) -> torch.amp.GradScaler:
        scaler = torch.amp.GradScaler("cpu", init_scale=2.0**10, growth_interval=1)
        self.made.append(scaler)
        return scaler


def test_grad_scaler_state_resumes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    torch.set_num_threads(1)
    settings = StageSettings(**SETTINGS, unlabelled_loss="none")  # 6 iterations, state saved at 2 and 4
    plain = train_stage(_data(), settings, MODEL, _job(tmp_path, "plain"), CPU)
    _ScaledFp32.made.clear()
    monkeypatch.setattr(stage_module, "resolve_precision", lambda amp, device: _ScaledFp32(None, "cpu"))
    scaled = train_stage(_data(), settings, MODEL, _job(tmp_path, "scaled"), CPU)
    assert _ScaledFp32.made[-1].get_scale() == 2.0 ** (10 + 6)

    crashed = _job(tmp_path, "crash")
    real_save = stage_module.save_state

    def save_then_die(path, key, run, *rest):
        real_save(path, key, run, *rest)
        if run.iteration == 4:
            raise KeyboardInterrupt("simulated kill")

    monkeypatch.setattr(stage_module, "save_state", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_stage(_data(), settings, MODEL, crashed, CPU)
    assert torch.load(crashed.state, weights_only=True)["scaler"]["scale"] == 2.0 ** (10 + 4)
    monkeypatch.setattr(stage_module, "save_state", real_save)
    capsys.readouterr()
    resumed = train_stage(_data(), settings, MODEL, crashed, CPU)
    # resumed at 4 (a restart would also end at 2^16), and 2 steps on from the saved 2^14, not from a fresh 2^10
    assert "resuming crash.pt from iteration 4" in capsys.readouterr().out
    assert _ScaledFp32.made[-1].get_scale() == 2.0 ** (10 + 6), "the scale continues from the saved state"

    # power-of-two loss scaling is exact in fp32: the scaled path computes the plain path's weights
    reference = load_checkpoint(plain)[0]
    for path in (scaled, resumed):
        weights = load_checkpoint(path)[0]
        assert all(torch.equal(reference[key], weights[key]) for key in reference)


def test_fp16_autocast_and_scaler_run_where_amp_is_enabled(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The real fp16 path (autocast + GradScaler), run on the CPU by enabling AMP there (slow on CPUs: 2 steps)."""
    torch.set_num_threads(1)
    monkeypatch.setattr(device_module, "AMP_DEVICE_TYPES", ("cuda", "cpu"))
    contexts, scaled = [], []
    real_autocast, real_scale = device_module.Precision.autocast, torch.amp.GradScaler.scale

    def spy_autocast(self):
        contexts.append(real_autocast(self))
        return contexts[-1]

    def spy_scale(self, outputs):
        scaled.append(outputs)
        return real_scale(self, outputs)

    monkeypatch.setattr(device_module.Precision, "autocast", spy_autocast)
    monkeypatch.setattr(torch.amp.GradScaler, "scale", spy_scale)
    settings = StageSettings(**{**SETTINGS, "iterations": 2}, unlabelled_loss="none", amp="fp16")
    path = train_stage(_data(), settings, MODEL, _job(tmp_path, "fp16"), CPU)
    weights, meta = load_checkpoint(path)
    assert meta["precision"] == "fp16"
    assert all(torch.isfinite(w).all() for w in weights.values() if w.dtype.is_floating_point)
    assert len(scaled) == 2, "each step's loss goes through the GradScaler"
    forward = [c for c in contexts if isinstance(c, torch.autocast)]
    assert len(forward) >= 2 and all(c.fast_dtype == torch.float16 for c in forward)


def test_fp32_on_a_gpu_that_runs_convolutions_in_tf32_is_recorded_as_tf32(monkeypatch: pytest.MonkeyPatch) -> None:
    """PyTorch runs cuDNN's fp32 convolutions in TensorFloat-32 on Ampere and newer: the checkpoint says so."""
    conv = torch.backends.cudnn.conv
    monkeypatch.setattr(torch.cuda, "get_device_capability", lambda device=None: (8, 0))
    assert conv.fp32_precision == "tf32"  # PyTorch's default
    assert Precision(None, "cuda").label == "tf32" and Precision("bf16", "cuda").label == "bf16"
    try:
        conv.fp32_precision = "ieee"
        assert Precision(None, "cuda").label == "fp32"
    finally:
        conv.fp32_precision = "tf32"
    monkeypatch.setattr(torch.cuda, "get_device_capability", lambda device=None: (7, 5))  # Turing: no TF32
    assert Precision(None, "cuda").label == "fp32" and Precision(None, "cpu").label == "fp32"
