"""Stage training and pseudo-labelling throughput beside a bare model in the same run.

    python benchmarks/stage_throughput.py [--size 96 160] [--iterations 30] [--threads 2]

Prints images/s of (a) a bare forward + backward + SGD step on random tensors of the stage's batch
(labelled + MixView images), (b) a real MixView stage (`g2a.train.stage.train_stage`: sampling,
augmentation, the online prediction ỹ_i = N_i(x_i), MixView, loss, logging), (c) bare batched inference
and (d) `g2a.pseudolabel.pseudolabel` on a frame store, and the ratios (b)/(a) and (d)/(c). The goal is at
least 0.85 for both. (d) is end to end; it is also shown without the model rebuild, a fixed cost per job.
Numbers are only comparable within one run on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from g2a.device import set_threads
from g2a.inference import model_from_checkpoint
from g2a.models import build_model, checkpoint_provenance, forward_padded, save_checkpoint
from g2a.pseudolabel import pseudolabel
from g2a.train.curve import read_curve
from g2a.train.pools import LabelledPool, UnlabelledPool
from g2a.train.settings import ModelSettings, StageSettings
from g2a.train.stage import StageData, StageJob, train_stage

CLASSES = [f"c{k}" for k in range(9)]


def bare_train(batch: int, size: tuple[int, int], iterations: int) -> float:
    """Images/s of forward + backward + step on random tensors."""
    torch.manual_seed(0)
    model = build_model(9).train()
    optimizer = torch.optim.SGD(model.parameters(), lr=0.01, momentum=0.9, weight_decay=1e-4)
    x = torch.randn(batch, 3, *size).contiguous(memory_format=torch.channels_last)
    y = torch.randint(0, 9, (batch, *size))
    for step in range(iterations + 3):
        if step == 3:
            start = time.perf_counter()
        optimizer.zero_grad(set_to_none=True)
        F.cross_entropy(forward_padded(model, x), y).backward()
        optimizer.step()
    return batch * iterations / (time.perf_counter() - start)


@torch.inference_mode()
def bare_infer(batch: int, size: tuple[int, int], frames: int) -> float:
    model = build_model(9).eval()
    x = torch.randn(batch, 3, *size).contiguous(memory_format=torch.channels_last)
    forward_padded(model, x)
    start = time.perf_counter()
    for _ in range(frames // batch):
        forward_padded(model, x).argmax(dim=1)
    return batch * (frames // batch) / (time.perf_counter() - start)


def stage_rate(settings: StageSettings, size: tuple[int, int], folder: Path) -> float:
    rng = np.random.default_rng(0)
    frames = 64
    images = rng.integers(0, 256, (frames, *size, 3), dtype=np.uint8)
    labels = rng.integers(0, 9, (frames, *size), dtype=np.uint8)
    data = StageData(LabelledPool.concat([(images, labels)]), UnlabelledPool.concat([images[::-1].copy()]),
                     num_classes=9, ignore_index=255)
    job = StageJob(folder / "N2.pt", folder / "N2.curve.csv", folder / "N2.state",
                   provenance={"stage": "bench", "dataset": "bench", "num_classes": 9, "classes": CLASSES,
                               "inputs": {}}, progress=False)
    start = time.perf_counter()
    train_stage(data, settings, ModelSettings(), job, torch.device("cpu"))
    elapsed = time.perf_counter() - start
    # the curve's own images/s leaves out model building; use its rows after the first (warm-up) window
    rates = np.array([float(row["images_per_s"]) for row in read_curve(job.curve)])
    return float(np.median(rates[1:])) if rates.size > 1 else settings.iterations * 16 / elapsed


def pseudolabel_rates(size: tuple[int, int], frames: int, batch: int, folder: Path) -> tuple[float, float]:
    """Frames/s of `g2a.pseudolabel.pseudolabel` end to end, and without its fixed model-building cost.

    End to end covers reading the frame store, rebuilding the model from its checkpoint, the first (warm-up)
    batch, inference and writing the shard. The second figure subtracts the model rebuild, timed on its own
    (`g2a.inference.model_from_checkpoint`), which does not grow with the number of frames.
    """
    from g2a.data.store import write_frame_store_arrays

    rng = np.random.default_rng(1)
    images = rng.integers(0, 256, (frames, *size, 3), dtype=np.uint8)
    store = folder / "uav02.h5"
    write_frame_store_arrays(store, images, None, frames=[f"f{k}" for k in range(frames)],
                             attrs={"dataset": "bench", "list": "uav02", "source_root": "-", "source_csv": "-",
                                    "num_classes": 9, "ignore_index": 255, "source_sha256": "-",
                                    "g2a_version": "bench"})
    checkpoint = folder / "N1.pt"
    provenance = checkpoint_provenance(config={}, inputs={}, seed=0, num_classes=9, classes=CLASSES,
                                       dataset="bench")
    save_checkpoint(checkpoint, build_model(9).state_dict(), provenance)
    start = time.perf_counter()
    model_from_checkpoint(checkpoint, torch.device("cpu"))
    rebuild = time.perf_counter() - start
    start = time.perf_counter()
    pseudolabel(checkpoint, store, folder / "X2.h5", height=2, device=torch.device("cpu"), batch_size=batch,
                progress=False)
    elapsed = time.perf_counter() - start
    return frames / elapsed, frames / max(elapsed - rebuild, 1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160])
    parser.add_argument("--iterations", type=int, default=30)
    parser.add_argument("--batch", type=int, default=8, help="labelled = unlabelled batch of the stage")
    parser.add_argument("--infer-batch", type=int, default=32)
    parser.add_argument("--frames", type=int, default=256, help="frames to pseudo-label")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3, help="alternating inference rounds (median)")
    args = parser.parse_args()
    set_threads(args.threads)
    size = (args.size[0], args.size[1])
    settings = StageSettings(iterations=args.iterations, batch_labelled=args.batch, batch_unlabelled=args.batch,
                             checkpoint_every=10_000)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        bare = bare_train(2 * args.batch, size, args.iterations // 2)
        stage = stage_rate(settings, size, folder)
        # inference is short: alternate bare and pseudo-labelling runs and take medians, so that a burst of
        # load from elsewhere on the machine hits both sides alike
        rounds = [(bare_infer(args.infer_batch, size, args.frames),
                   *pseudolabel_rates(size, args.frames, args.infer_batch, folder)) for _ in range(args.repeats)]
    infer, labelled, steady = (float(np.median(column)) for column in zip(*rounds, strict=True))
    print(f"size {size[0]}x{size[1]}, threads {args.threads}, stage batch {args.batch}+{args.batch}")
    print(f"bare forward+backward+step : {bare:7.1f} images/s")
    print(f"MixView stage (train_stage): {stage:7.1f} images/s   ratio {stage / bare:.2f} (goal >= 0.85)")
    print(f"bare batched inference     : {infer:7.1f} images/s   (median of {args.repeats})")
    print(f"g2a pseudolabel, end to end: {labelled:7.1f} images/s   ratio {labelled / infer:.2f} (goal >= 0.85; "
          f"{args.frames} frames)")
    print(f"  without the model rebuild: {steady:7.1f} images/s   ratio {steady / infer:.2f}")


if __name__ == "__main__":
    main()
