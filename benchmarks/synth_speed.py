"""Speed of the synthetic street generator on one core: frames/s of `g2a.synth.generate` with 1 worker,
PNG writing included, into a temporary folder.

Example: python benchmarks/synth_speed.py --size 96 160 --frames 40 --repeats 3
Reports wall-clock frames/s (best and median of the repeats) and CPU frames/s (process time, which other
processes on the same cores disturb less). Every repeat builds the world's tiles anew (`generate` with one
worker clears its renderer cache when it ends), so each is the rate of a fresh run, tiles included.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from g2a.config import load_config  # noqa: E402 (thread limits first)
from g2a.data.spec import dataset_from_config  # noqa: E402
from g2a.synth import SynthOptions, generate  # noqa: E402

CONFIG = Path(__file__).resolve().parents[1] / "config" / "config.yaml"


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160], metavar=("H", "W"),
                        help="rendered resolution (default: %(default)s)")
    parser.add_argument("--frames", type=int, default=40, help="frames per height (10 heights + test)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    return parser.parse_args()


def main() -> None:
    args = parse_args()
    entry = dict(load_config(CONFIG)["datasets"]["synth"])
    options = SynthOptions(seed=args.seed, frames_per_height=args.frames, test_frames=args.frames,
                           resolution=(args.size[0], args.size[1]), workers=1)
    walls, cpus, frames = [], [], 0
    with tempfile.TemporaryDirectory(prefix="synth_speed.") as tmp:
        for repeat in range(args.repeats):
            root = Path(tmp) / f"run{repeat}"
            entry["root"] = str(root)
            spec = dataset_from_config("synth", entry)
            wall, cpu = time.perf_counter(), time.process_time()
            summary = generate(root, spec, options, progress=False)
            walls.append(time.perf_counter() - wall)
            cpus.append(time.process_time() - cpu)
            frames = summary["frames"]
    rates = [frames / w for w in walls]
    print(f"resolution {args.size[0]}x{args.size[1]}, {frames} frames per run, 1 worker, {args.repeats} runs")
    print(f"wall frames/s: best {max(rates):.1f}, median {statistics.median(rates):.1f}")
    print(f"cpu  frames/s: best {frames / min(cpus):.1f}, median {frames / statistics.median(cpus):.1f}")


if __name__ == "__main__":
    main()
