"""What the generator's view distance changes: the same frames rendered with the default cull distance
(g2a.synth.render.VIEW_DISTANCE, 90 m) and with a far one, compared pixel by pixel, per height.

Example: python benchmarks/view_distance.py --heights 1 2 5 10 --frames 12 --far 600 --markdown out.md
Per height: the share of pixels whose label differs, the share the default labels Sky where the far render
sees an object (what is beyond the cull distance shows as sky), the mean absolute RGB difference (0-255), and
each render's seconds (one core). Frames are spread evenly along the route of world 0 (the training world).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402 (thread limit first)

from g2a.synth.camera import route_pose  # noqa: E402
from g2a.synth.classes import SKY  # noqa: E402
from g2a.synth.render import VIEW_DISTANCE, Renderer  # noqa: E402
from g2a.synth.world import World  # noqa: E402


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--heights", type=float, nargs="+", default=[1.0, 2.0, 5.0, 10.0])
    parser.add_argument("--frames", type=int, default=12, help="frames per height, spread over the route")
    parser.add_argument("--route-frames", type=int, default=200, help="frames of the route (config frames_per_height)")
    parser.add_argument("--far", type=float, default=600.0, help="the far view distance (m)")
    parser.add_argument("--size", type=int, nargs=2, default=[96, 160], metavar=("H", "W"))
    parser.add_argument("--seed", type=int, default=0, help="the generator's seed (config synth.seed)")
    parser.add_argument("--markdown", type=Path, help="also write the table here")
    return parser.parse_args(argv)


def compare(seed: int, size: tuple[int, int], heights: list[float], frames: list[int], far: float
            ) -> list[dict[str, float]]:
    """A row per height: label and colour differences between the default and the far view distance."""
    world = World(seed, 0)
    near_renderer = Renderer(world, *size)
    far_renderer = Renderer(world, *size, view_distance=far)
    rows = []
    for height in heights:
        changed = hidden = colour = 0.0
        seconds = {"near": 0.0, "far": 0.0}
        for k in frames:
            pose = route_pose(world.params, k, height)
            out = {}
            for name, renderer in (("near", near_renderer), ("far", far_renderer)):
                start = time.process_time()
                out[name] = renderer.render(pose, np.random.default_rng(k))
                seconds[name] += time.process_time() - start
            (near_rgb, near_label), (far_rgb, far_label) = out["near"], out["far"]
            changed += float(np.mean(near_label != far_label))
            hidden += float(np.mean((near_label == SKY) & (far_label != SKY)))
            colour += float(np.mean(np.abs(near_rgb.astype(np.int16) - far_rgb.astype(np.int16))))
        n = len(frames)
        rows.append({"height": height, "labels_changed": changed / n, "sky_in_place_of_objects": hidden / n,
                     "mean_abs_rgb": colour / n, "s_per_frame_default": seconds["near"] / n,
                     "s_per_frame_far": seconds["far"] / n})
    return rows


def markdown(rows: list[dict[str, float]], far: float, cpu: str = "") -> str:
    """The rows as a Markdown table; `cpu`: a last line naming the CPU that timed them."""
    lines = [f"| height | labels changed | sky in place of objects | mean abs RGB | s/frame at {VIEW_DISTANCE:g} m "
             f"| s/frame at {far:g} m |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['height']:g} m | {100 * r['labels_changed']:.2f} % | "
                     f"{100 * r['sky_in_place_of_objects']:.2f} % | {r['mean_abs_rgb']:.2f} | "
                     f"{r['s_per_frame_default']:.3f} | {r['s_per_frame_far']:.3f} |")
    if cpu:
        lines += ["", f"Seconds of CPU time on one thread of {cpu}."]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    frames = sorted({int(round(v)) for v in np.linspace(0, args.route_frames - 1, args.frames)})
    from g2a.device import cpu_model

    text = markdown(compare(args.seed, tuple(args.size), args.heights, frames, args.far), args.far, cpu_model())
    print(text, end="")
    if args.markdown:
        args.markdown.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
