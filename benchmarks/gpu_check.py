"""Train a few iterations on the CPU and on CUDA (fp32, bf16, fp16) from the same start; compare the losses.

    python benchmarks/gpu_check.py [--iterations 20] [--batch 8] [--size 96 160] [--threads 2]

The default DeepLabV3+ starts from one seeded initialisation and trains on the same fixed, seeded batches
(class-colour images plus noise, so the loss falls) on each device. Dropout is switched off (the CPU and CUDA
random streams differ), cuDNN runs deterministically and fp32 means IEEE fp32 (no TF32) for the comparison.
Prints per-iteration losses side by side, the max relative difference to the CPU and images/s of each.
Exit status 1 if the CUDA fp32 losses differ from the CPU's by more than --tolerance (relative), or any
loss is not finite; mixed precision is reported, not judged (bf16 keeps 8 bits of mantissa). Without CUDA it
prints the CPU figures only and exits 0.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from g2a.augment import normalize, to_float
from g2a.device import Precision, set_threads
from g2a.losses import cross_entropy
from g2a.models import build_model, forward_padded

IGNORE = 255
WARMUP = 2  # iterations left out of the images/s figure (cuDNN set-up, first allocations)


@dataclass
class Result:
    name: str
    losses: list[float]
    images_per_s: float


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160], metavar=("H", "W"))
    parser.add_argument("--classes", type=int, default=9)
    parser.add_argument("--encoder", default="tu-mobilenetv3_small_100")
    parser.add_argument("--lr", type=float, default=0.01)
    parser.add_argument("--threads", type=int, default=2, help="CPU threads")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--tolerance", type=float, default=1e-2,
                        help="max relative difference of CUDA fp32 losses to the CPU's (default: %(default)s)")
    return parser.parse_args(argv)


def make_batches(count: int, batch: int, size: tuple[int, int], classes: int,
                 seed: int) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """`count` fixed (uint8 images (B, H, W, 3), labels (B, H, W)) batches: blocky labels, colour + noise."""
    rng = np.random.default_rng(seed)
    palette = rng.integers(0, 256, (classes, 3))
    batches = []
    for _ in range(count):
        cells = rng.integers(0, classes, (batch, size[0] // 8 + 1, size[1] // 8 + 1))
        labels = cells.repeat(8, axis=1).repeat(8, axis=2)[:, : size[0], : size[1]]
        noise = rng.integers(-25, 26, (*labels.shape, 3))
        images = np.clip(palette[labels] + noise, 0, 255).astype(np.uint8)
        batches.append((torch.from_numpy(images), torch.from_numpy(labels.astype(np.uint8))))
    return batches


def _no_dropout(model: nn.Module) -> nn.Module:
    for module in model.modules():
        if isinstance(module, nn.Dropout):
            module.p = 0.0
    return model


def initial_state(classes: int, encoder: str, seed: int) -> dict[str, torch.Tensor]:
    torch.manual_seed(seed)
    return {k: v.clone() for k, v in build_model(classes, encoder=encoder).state_dict().items()}


def train(state: dict[str, torch.Tensor], batches: list[tuple[torch.Tensor, torch.Tensor]], device: torch.device,
          amp: str | None, classes: int, encoder: str, lr: float) -> Result:
    """Per-iteration losses and images/s of SGD from `state` on `batches` (one step per batch)."""
    model = build_model(classes, encoder=encoder)
    model.load_state_dict(state)
    model = _no_dropout(model).to(device).train()
    optimizer = torch.optim.SGD(model.parameters(), lr=lr, momentum=0.9, weight_decay=1e-4)
    precision = Precision(amp, device.type)
    scaler = precision.grad_scaler()
    losses, started = [], time.perf_counter()
    for step, (images, labels) in enumerate(batches):
        if step == WARMUP:
            _sync(device)
            started = time.perf_counter()
        x = normalize(to_float(images.to(device)))
        with precision.autocast():
            logits = forward_padded(model, x)
        loss = cross_entropy(logits, labels.to(device).long(), IGNORE)
        optimizer.zero_grad(set_to_none=True)
        if scaler is None:
            loss.backward()
            optimizer.step()
        else:
            scaler.scale(loss).backward()
            scaler.step(optimizer)
            scaler.update()
        losses.append(float(loss.detach()))
    _sync(device)
    timed = max(len(batches) - WARMUP, 1) * batches[0][0].shape[0]
    name = f"{device.type} {precision.label}"
    return Result(name, losses, timed / max(time.perf_counter() - started, 1e-9))


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def deterministic_cuda() -> None:
    """cuDNN picks the same (deterministic) algorithms every run; fp32 convolutions and matmuls in IEEE fp32."""
    torch.backends.cudnn.deterministic = True
    torch.backends.cudnn.benchmark = False
    torch.backends.cudnn.conv.fp32_precision = "ieee"
    torch.backends.cuda.matmul.fp32_precision = "ieee"


def max_relative_difference(losses: list[float], reference: list[float]) -> float:
    return max(abs(a - b) / max(abs(b), 1e-12) for a, b in zip(losses, reference, strict=True))


def report(results: list[Result]) -> str:
    """Losses side by side, then the max relative difference to the first result and images/s."""
    reference = results[0]
    lines = ["iteration  " + "  ".join(f"{r.name:>12}" for r in results)]
    for step in range(len(reference.losses)):
        lines.append(f"{step + 1:>9}  " + "  ".join(f"{r.losses[step]:>12.6f}" for r in results))
    lines.append("")
    for r in results:
        difference = max_relative_difference(r.losses, reference.losses)
        lines.append(f"{r.name:>12}: {r.images_per_s:9.1f} images/s, max relative loss difference to "
                     f"{reference.name}: {difference:.2e}")
    return "\n".join(lines)


def check(results: list[Result], tolerance: float) -> list[str]:
    """Problems: non-finite losses anywhere, CUDA fp32 farther than `tolerance` from the CPU."""
    problems = [f"{r.name}: non-finite loss" for r in results if not all(math.isfinite(v) for v in r.losses)]
    cpu = results[0]
    for r in results[1:]:
        if r.name == "cuda fp32" and max_relative_difference(r.losses, cpu.losses) > tolerance:
            problems.append(f"cuda fp32 losses differ from the CPU's by more than {tolerance:g} (relative)")
    return problems


def run(args: argparse.Namespace) -> int:
    set_threads(args.threads)
    batches = make_batches(args.iterations, args.batch, tuple(args.size), args.classes, args.seed)
    state = initial_state(args.classes, args.encoder, args.seed)
    common = dict(classes=args.classes, encoder=args.encoder, lr=args.lr)
    results = [train(state, batches, torch.device("cpu"), None, **common)]
    if not torch.cuda.is_available():
        print("no CUDA device: CPU figures only")
    else:
        deterministic_cuda()
        cuda = torch.device("cuda")
        print(f"CUDA device: {torch.cuda.get_device_name(cuda)}")
        results.append(train(state, batches, cuda, None, **common))
        for amp in ("bf16", "fp16"):
            if amp == "bf16" and not torch.cuda.is_bf16_supported(including_emulation=False):
                print("bf16: not native on this GPU, skipped")
                continue
            results.append(train(state, batches, cuda, amp, **common))
    print(f"{args.encoder}, batch {args.batch} at {args.size[0]}x{args.size[1]}, {args.iterations} iterations, "
          f"{args.threads} CPU threads")
    print(report(results))
    problems = check(results, args.tolerance)
    for problem in problems:
        print(f"FAIL: {problem}")
    if not problems:
        print("OK" if len(results) > 1 else "OK (CPU only)")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(run(parse_args()))
