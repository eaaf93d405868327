"""Device selection, mixed precision, CPU thread count and seeding."""

from __future__ import annotations

import contextlib
import logging
import os
import platform
from dataclasses import dataclass
from pathlib import Path

import torch

from g2a.errors import ConfigError
from g2a.train.settings import AMP_MODES

log = logging.getLogger(__name__)


def resolve_device(name: str = "auto") -> torch.device:
    """'auto' -> CUDA when available, else CPU; 'cpu'; 'cuda' or 'cuda:N' (ConfigError when absent; cuda:N
    becomes the current CUDA device)."""
    name = str(name).strip().lower()
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda" or name.startswith("cuda:"):
        try:
            device = torch.device(name)
        except RuntimeError:
            raise ConfigError(f"invalid device {name!r} (key device)",
                              fix="use auto, cpu, cuda or cuda:N") from None
        if not torch.cuda.is_available():
            built = torch.version.cuda or "none (CPU-only build)"
            raise ConfigError(
                f"device {name!r} requested but CUDA is not available (torch {torch.__version__}, CUDA build "
                f"{built}, no GPU visible)",
                fix="set `device: auto` or `device: cpu` in the config, or check nvidia-smi and "
                    "CUDA_VISIBLE_DEVICES",
            )
        count = torch.cuda.device_count()
        if device.index is not None and device.index >= count:
            raise ConfigError(f"device {name!r} requested but only {count} CUDA device(s) are visible",
                              fix=f"use cuda:0 .. cuda:{count - 1} or `device: auto`")
        if device.index is not None and int(os.environ.get("WORLD_SIZE", "1")) == 1:  # torchrun: LOCAL_RANK's
            torch.cuda.set_device(device)  # what asks "the current device" (bf16 support, pinned copies) asks it
        return device
    raise ConfigError(f"unknown device {name!r} (key device)", fix="use auto, cpu, cuda or cuda:N")


def hardware(device: torch.device) -> dict[str, str | int]:
    """What a model was computed on: device, CPU model, torch build and threads. Float results differ in their
    last bits between CPUs (and GPUs), and training lets those bits grow: the same seed on another machine is
    another run."""
    name = f"cuda: {torch.cuda.get_device_name(device)}" if device.type == "cuda" else device.type
    return {"device": name, "cpu": cpu_model(), "torch": str(torch.__version__), "threads": torch.get_num_threads()}


def cpu_model() -> str:
    """The CPU's model name (Linux /proc/cpuinfo; elsewhere platform.processor())."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def set_threads(n: int) -> None:
    """Use `n` intra-op threads (and `n` inter-op threads where that can still be set).

    torch allows the inter-op pool size to be set only once, before any inter-op work has run; later
    attempts raise RuntimeError, which is ignored (the intra-op count is what matters for CPU training).
    """
    if n < 1:
        raise ConfigError(f"the thread count must be >= 1, got {n}", fix="set threads to a positive integer")
    torch.set_num_threads(n)
    if torch.get_num_interop_threads() == n:
        return
    try:
        torch.set_num_interop_threads(n)
    except RuntimeError as error:
        log.debug("inter-op threads left at %d: %s", torch.get_num_interop_threads(), error)


AMP_DTYPES = {"bf16": torch.bfloat16, "fp16": torch.float16}
# device types where autocast is used; elsewhere the option is ignored (bf16 on a CPU without native bf16
# is 6-10x slower than fp32, so the same config must not slow CPU runs down)
AMP_DEVICE_TYPES: tuple[str, ...] = ("cuda",)


@dataclass(frozen=True)
class Precision:
    """The effective arithmetic of a run: fp32 (mode None) or autocast to bf16 / fp16 on `device_type`."""

    mode: str | None = None
    device_type: str = "cpu"

    @property
    def label(self) -> str:
        """The precision a checkpoint records: the autocast mode, else what fp32 means on the device."""
        if self.mode is not None:
            return self.mode
        return cuda_fp32_label() if self.device_type == "cuda" else "fp32"

    def autocast(self) -> contextlib.AbstractContextManager:
        """A context that runs the forward pass in this precision (a no-op context for fp32)."""
        if self.mode is None:
            return contextlib.nullcontext()
        return torch.autocast(self.device_type, dtype=AMP_DTYPES[self.mode])

    def grad_scaler(self) -> torch.amp.GradScaler | None:
        """fp16 needs loss scaling (its range is too small for small gradients); bf16 and fp32 do not."""
        if self.mode != "fp16":
            return None
        return torch.amp.GradScaler(self.device_type)


def cuda_fp32_label() -> str:
    """"tf32" where cuDNN runs fp32 convolutions in TensorFloat-32 (PyTorch's default on Ampere and newer
    GPUs: a 10-bit mantissa), else "fp32"; for the current CUDA device."""
    tf32 = torch.backends.cudnn.conv.fp32_precision == "tf32"
    return "tf32" if tf32 and torch.cuda.get_device_capability() >= (8, 0) else "fp32"


def resolve_precision(amp: str | None, device: torch.device, key: str = "train.amp") -> Precision:
    """The precision that config value `amp` (None, "bf16", "fp16") gives on `device`.

    Off the devices of AMP_DEVICE_TYPES (the CPU) the option is ignored with one warning, so that one config
    runs everywhere; on CUDA, bf16 on a GPU without native bf16 (before Ampere) is a ConfigError.
    """
    if amp is None:
        return Precision(None, device.type)
    if amp not in AMP_MODES:
        raise ConfigError(f"{key} is {amp!r}", fix=f"use null (fp32) or one of {', '.join(AMP_MODES)}")
    if device.type not in AMP_DEVICE_TYPES:
        log.warning("%s: %s ignored on %s (mixed precision is used on CUDA only); computing in fp32",
                    key, amp, device.type)
        return Precision(None, device.type)
    if amp == "bf16" and device.type == "cuda" and not torch.cuda.is_bf16_supported(including_emulation=False):
        raise ConfigError(f"{key}: bf16 requested but {torch.cuda.get_device_name(device)} has no native bf16",
                          fix="use fp16 (with loss scaling) or null")
    return Precision(amp, device.type)


def to_device(frames: torch.Tensor, device: torch.device) -> torch.Tensor:
    """Move uint8 frames (4x less to copy than float32) to `device`; pinned for an asynchronous copy on CUDA."""
    if device.type != "cuda":
        return frames.to(device)
    return frames.pin_memory().to(device, non_blocking=True)
