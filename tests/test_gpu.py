"""On CUDA (skipped without): a few iterations match the CPU's; a MixView stage trains with bf16 / fp16; a stage
killed on CUDA resumes to the uninterrupted weights."""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import pytest
import torch
from test_train import MODEL, SETTINGS, _data, _job, _killed_after_first_save

from g2a.inference import model_from_checkpoint, predict_batches
from g2a.models import load_checkpoint
from g2a.train import stage as stage_module
from g2a.train.settings import StageSettings
from g2a.train.stage import train_stage

pytestmark = [pytest.mark.gpu, pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")]
GPU_CHECK = Path(__file__).resolve().parents[1] / "benchmarks" / "gpu_check.py"


def _gpu_check():
    spec = importlib.util.spec_from_file_location("gpu_check", GPU_CHECK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _native_bf16() -> bool:
    return torch.cuda.is_bf16_supported(including_emulation=False)


@pytest.fixture
def cuda_backend_flags():
    """gpu_check's deterministic settings for one test, then the process's own again (the stages' default)."""
    flags = [(torch.backends.cudnn, "deterministic"), (torch.backends.cudnn, "benchmark"),
             (torch.backends.cudnn.conv, "fp32_precision"), (torch.backends.cuda.matmul, "fp32_precision")]
    saved = [(owner, name, getattr(owner, name)) for owner, name in flags]
    yield
    for owner, name, value in saved:
        setattr(owner, name, value)


def test_cuda_fp32_losses_match_the_cpu(cuda_backend_flags: None) -> None:
    check = _gpu_check()
    check.deterministic_cuda()
    batches = check.make_batches(4, 2, (32, 48), 9, seed=0)
    state = check.initial_state(9, "tu-mobilenetv3_small_100", seed=0)
    common = dict(classes=9, encoder="tu-mobilenetv3_small_100", lr=0.01)
    cpu = check.train(state, batches, torch.device("cpu"), None, **common)
    cuda = check.train(state, batches, torch.device("cuda"), None, **common)
    assert check.max_relative_difference(cuda.losses, cpu.losses) < 1e-2, (cpu.losses, cuda.losses)
    for amp in ("bf16", "fp16") if _native_bf16() else ("fp16",):
        mixed = check.train(state, batches, torch.device("cuda"), amp, **common)
        assert all(math.isfinite(v) for v in mixed.losses) and mixed.name == f"cuda {amp}"


@pytest.mark.parametrize("amp", [None, "bf16", "fp16"])
def test_mixview_stage_and_inference_on_cuda(tmp_path: Path, amp: str | None) -> None:
    if amp == "bf16" and not _native_bf16():
        pytest.skip(f"{torch.cuda.get_device_name()} has no native bf16 (train.amp: bf16 is refused there)")
    cuda = torch.device("cuda")
    settings = StageSettings(**SETTINGS, amp=amp)  # 6 iterations, resumable state saved at 2 and 4
    path = train_stage(_data(), settings, MODEL, _job(tmp_path, "cuda"), cuda)
    weights, meta = load_checkpoint(path)
    tf32 = torch.cuda.get_device_capability() >= (8, 0)  # cuDNN's default: fp32 convolutions in TF32 there
    assert meta["precision"] == (amp or ("tf32" if tf32 else "fp32"))
    assert all(w.device.type == "cpu" and torch.isfinite(w).all() for w in weights.values()
               if w.dtype.is_floating_point)
    model, _ = model_from_checkpoint(path, cuda)
    images = _data().labelled.images.numpy()
    labels, confidence = next(predict_batches(model, images, 4, cuda, with_confidence=True))
    assert labels.shape == (4, *images.shape[1:3]) and ((confidence > 0) & (confidence <= 1)).all()


@pytest.mark.parametrize("amp", [None, "fp16"])
def test_a_stage_killed_on_cuda_resumes_to_the_uninterrupted_weights(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                     capsys: pytest.CaptureFixture[str],
                                                                     cuda_backend_flags: None,
                                                                     amp: str | None) -> None:
    """The restore steps only a GPU runs: optimiser state loaded on the CPU onto CUDA parameters, the CUDA RNG
    state, fp16's GradScaler scale. The resumed checkpoint is the uninterrupted one's to rounding (CUDA's
    bilinear upsampling adds its gradients atomically, in no fixed order, even with cuDNN deterministic)."""
    _gpu_check().deterministic_cuda()
    cuda = torch.device("cuda")
    settings = StageSettings(**SETTINGS, amp=amp)  # 6 iterations, state saved at 2 (the kill) and 4
    reference = train_stage(_data(), settings, MODEL, _job(tmp_path, "whole"), cuda)
    crashed = _killed_after_first_save(settings, _job(tmp_path, "crash"), monkeypatch, cuda)
    saved = torch.load(crashed.state, map_location="cpu", weights_only=True)
    assert (saved["scaler"] is not None) == (amp == "fp16") and saved["ranks"][0]["cuda_rng"] is not None
    capsys.readouterr()
    resumed = train_stage(_data(), settings, MODEL, crashed, cuda)
    assert "resuming crash.pt from iteration 2" in capsys.readouterr().out
    whole, again = load_checkpoint(reference)[0], load_checkpoint(resumed)[0]
    floats = [key for key in whole if whole[key].dtype.is_floating_point]
    assert all(torch.allclose(whole[key], again[key], rtol=1e-3, atol=1e-4) for key in floats), "resumed weights"
    assert all(torch.equal(whole[key], again[key]) for key in whole if key not in floats)  # BatchNorm's counts


@pytest.mark.parametrize("amp", [None, "fp16"])
def test_a_resumed_cuda_stage_takes_the_saved_optimiser_and_scaler_state(tmp_path: Path,
                                                                         monkeypatch: pytest.MonkeyPatch,
                                                                         cuda_backend_flags: None,
                                                                         amp: str | None) -> None:
    """What the weights' tolerance cannot show: SGD's momentum buffers come back on the GPU exactly as saved, and
    fp16's GradScaler takes the saved scale (set here to 1024, which a fresh scaler, at 65536, never has)."""
    cuda = torch.device("cuda")
    settings = StageSettings(**SETTINGS, amp=amp)
    crashed = _killed_after_first_save(settings, _job(tmp_path, "crash"), monkeypatch, cuda)
    saved = torch.load(crashed.state, map_location="cpu", weights_only=True)
    if amp == "fp16":
        saved["scaler"]["scale"] = 1024.0
        torch.save(saved, crashed.state)
    restored: dict = {}
    real_load_state = stage_module.load_state

    def spy_load_state(path, key, run):
        resumed = real_load_state(path, key, run)
        restored["scale"] = None if run.scaler is None else run.scaler.get_scale()
        restored["momentum"] = [state["momentum_buffer"].clone() for state in run.optimizer.state.values()]
        return resumed

    monkeypatch.setattr(stage_module, "load_state", spy_load_state)
    train_stage(_data(), settings, MODEL, crashed, cuda)
    assert restored["scale"] == (1024.0 if amp == "fp16" else None)
    buffers = [state["momentum_buffer"] for state in saved["optimizer"]["state"].values()]
    assert len(restored["momentum"]) == len(buffers) and (buffers or amp == "fp16")  # fp16 may skip both steps
    assert all(m.device.type == "cuda" and torch.equal(m.cpu(), b)
               for m, b in zip(restored["momentum"], buffers, strict=True))
