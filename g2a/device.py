"""Device selection, CPU thread count and seeding."""

from __future__ import annotations

import logging
import random

import numpy as np
import torch

from g2a.errors import ConfigError

log = logging.getLogger(__name__)


def resolve_device(name: str = "auto") -> torch.device:
    """'auto' -> CUDA when available, else CPU; 'cpu'; 'cuda' or 'cuda:N' (ConfigError when absent)."""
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
        return device
    raise ConfigError(f"unknown device {name!r} (key device)", fix="use auto, cpu, cuda or cuda:N")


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


def seed_everything(seed: int) -> torch.Generator:
    """Seed Python's `random`, numpy's global RNG and torch (CPU and CUDA); return a fresh CPU generator.

    Use the returned generator for g2a's own random choices (e.g. MixView masks) so that they do not depend
    on how many random numbers other code has drawn.
    """
    random.seed(seed)
    np.random.seed(seed % 2**32)
    torch.manual_seed(seed)
    generator = torch.Generator(device="cpu")
    generator.manual_seed(seed)
    return generator
