"""Speed of a bare DeepLabV3+ (no data loading): training steps and inference, NCHW vs channels_last.

Example: python benchmarks/bare_model.py --encoder tu-mobilenetv3_small_100 --size 96 160 --batch 16
Figures are images/s (median and best of the interleaved runs); other processes on the same cores make
them noisy, and under contention the best run is the better estimate of the machine's speed.
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch
import torch.nn.functional as F

from g2a.device import resolve_device, set_threads
from g2a.models import build_model, forward_padded


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--encoder", default="tu-mobilenetv3_small_100")
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160], metavar=("H", "W"))
    parser.add_argument("--batch", type=int, default=16, help="training batch")
    parser.add_argument("--infer-batch", type=int, default=32, help="inference batch")
    parser.add_argument("--classes", type=int, default=9)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=10, help="timed steps per measurement")
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--repeats", type=int, default=3, help="measurements per setting (median reported)")
    parser.add_argument("--device", default="cpu")
    return parser.parse_args()


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def train_rate(model: torch.nn.Module, x: torch.Tensor, y: torch.Tensor, steps: int, warmup: int) -> float:
    """Images/s of forward + backward + SGD step."""
    model.train()
    optimizer = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9, weight_decay=1e-4)

    def step() -> None:
        optimizer.zero_grad(set_to_none=True)
        loss = F.cross_entropy(forward_padded(model, x), y, ignore_index=255)
        loss.backward()
        optimizer.step()

    for _ in range(warmup):
        step()
    sync(x.device)
    start = time.perf_counter()
    for _ in range(steps):
        step()
    sync(x.device)
    return steps * x.shape[0] / (time.perf_counter() - start)


def infer_rate(model: torch.nn.Module, x: torch.Tensor, steps: int, warmup: int) -> float:
    """Images/s of eval-mode forward passes under torch.inference_mode."""
    model.eval()
    with torch.inference_mode():
        for _ in range(warmup):
            forward_padded(model, x)
        sync(x.device)
        start = time.perf_counter()
        for _ in range(steps):
            forward_padded(model, x)
        sync(x.device)
    return steps * x.shape[0] / (time.perf_counter() - start)


def runs(rates: list[float]) -> str:
    return ", ".join(f"{rate:.1f}" for rate in rates)


def main() -> None:
    args = parse_args()
    set_threads(args.threads)
    device = resolve_device(args.device)
    height, width = args.size
    generator = torch.Generator().manual_seed(0)
    x_train = torch.rand(args.batch, 3, height, width, generator=generator).to(device)
    y_train = torch.randint(0, args.classes, (args.batch, height, width), generator=generator).to(device)
    x_infer = torch.rand(args.infer_batch, 3, height, width, generator=generator).to(device)
    print(f"torch {torch.__version__}, {device}, threads {torch.get_num_threads()}, encoder {args.encoder}, "
          f"{height}x{width}, train batch {args.batch}, infer batch {args.infer_batch}, "
          f"median of {args.repeats} x {args.steps} steps")
    models = {}
    for channels_last in (False, True):
        torch.manual_seed(0)
        name = "channels_last" if channels_last else "NCHW"
        models[name] = build_model(args.classes, encoder=args.encoder, channels_last=channels_last).to(device)
    train: dict[str, list[float]] = {name: [] for name in models}
    infer: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.repeats):  # interleaved, so that background load hits both settings alike
        for name, model in models.items():
            train[name].append(train_rate(model, x_train, y_train, args.steps, args.warmup))
            infer[name].append(infer_rate(model, x_infer, args.steps, args.warmup))
    for name in models:
        print(f"{name:>13}: train median {statistics.median(train[name]):6.1f} best {max(train[name]):6.1f} img/s"
              f" (runs {runs(train[name])}); infer median {statistics.median(infer[name]):6.1f} best "
              f"{max(infer[name]):6.1f} img/s (runs {runs(infer[name])})")

if __name__ == "__main__":
    main()
