"""How evenly the synthetic street's view changes with camera height: a cheap proxy for the Ground-only
mIoU curve (a model trained on the 1 m view, evaluated at 2..10 m).

Renders frames of the training world's route in memory at every height of the config's `synth` data set
(same frame indices at every height) and prints, per height: the pixel label agreement with the 1 m view,
the agreement with the previous height, the relative step of the agreement with 1 m, and the class shares.

Example: python benchmarks/height_shift.py --frames 20 --size 96 160
Aim: agreement with 1 m falling roughly linearly (similar steps), neighbour agreement roughly constant.
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402 (thread limits first)

from g2a.synth.classes import CLASS_NAMES, TARGET_SHARES  # noqa: E402
from g2a.synth.sample import class_shares, route_labels  # noqa: E402
from g2a.synth.writer import TRAIN_WORLD  # noqa: E402

HEIGHTS = tuple(float(h) for h in range(1, 11))


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160], metavar=("H", "W"))
    parser.add_argument("--frames", type=int, default=20, help="frames per height (default: %(default)s)")
    parser.add_argument("--stride", type=int, default=10, help="frame index step along the route")
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    frames = [args.stride * j for j in range(args.frames)]
    t0 = time.perf_counter()
    labels = route_labels(args.seed, TRAIN_WORLD, (args.size[0], args.size[1]), HEIGHTS, frames)
    wall = time.perf_counter() - t0
    n = len(HEIGHTS) * len(frames)
    print(f"{n} frames at {args.size[0]}x{args.size[1]} in {wall:.1f} s ({n / wall:.1f} frames/s incl. tiles)")
    short = [c[:5] for c in CLASS_NAMES]
    print("height  agree1m  step1m   agreePrev | " + " ".join(f"{c:>6}" for c in short))
    from_ground = [(labels[i] == labels[0]).mean() for i in range(len(HEIGHTS))]
    prev = [float("nan")] + [(labels[i] == labels[i - 1]).mean() for i in range(1, len(HEIGHTS))]
    for i, h in enumerate(HEIGHTS):
        step = "" if i < 2 else f"{from_ground[i] / from_ground[i - 1] - 1:+.1%}"
        sh = class_shares(labels[i])
        print(f"{h:5.0f}   {from_ground[i]:.3f}  {step:>7}   {prev[i]:.3f}     | "
              + " ".join(f"{v:6.3f}" for v in sh))
    overall = class_shares(labels)
    print("all heights shares | " + " ".join(f"{c}={v:.3f}" for c, v in zip(CLASS_NAMES, overall, strict=True)))
    ratios = {c: overall[CLASS_NAMES.index(c)] / t for c, t in TARGET_SHARES.items()}
    print("share / paper      | " + " ".join(f"{c}={r:.2f}" for c, r in ratios.items()))
    steps = np.array([from_ground[i] / from_ground[i - 1] - 1 for i in range(2, len(HEIGHTS))])
    change = from_ground[-1] / from_ground[1] - 1
    print(f"agree1m 2->10 m: {from_ground[1]:.3f} -> {from_ground[-1]:.3f} ({change:+.1%});"
          f" steps min {steps.min():+.1%} max {steps.max():+.1%}; abs-diff steps "
          + " ".join(f"{from_ground[i - 1] - from_ground[i]:.3f}" for i in range(2, len(HEIGHTS))))
    neighbour = np.array(prev[2:])
    print(f"agreePrev 2..10 m: min {neighbour.min():.3f} max {neighbour.max():.3f}")


if __name__ == "__main__":
    main()
