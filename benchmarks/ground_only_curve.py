"""The Ground-only curve of the synthetic street: train N1 on the 1 m view alone, evaluate it at every
flight height, print the mIoU per height, the relative steps between neighbouring heights and the
2 -> 10 m drop (the requirement: a steady fall of at least 30 %, every step under 10 %).

Runs the CLI end to end in a work folder per world: `g2a synth` (into <work>/seed<s>/data/synth, the config's
root `data/synth` under the world's folder, where every command runs), `g2a prepare`
(stores), `g2a train --stage N1` on car00 (no unlabelled loss), `g2a eval` on uav02..uav10.
`--seeds 0 1 2` draws several worlds (synth.seed), so that one world's luck is not the measure: it prints
each world's curve, then the curves side by side with their mean and the largest step of each.
About 6 minutes per world on 2 idle cores with 200 frames per height, 96x160 and 800 iterations (`--iterations
800`, N_1's default before 2,400; the default is the config's N_1, `stages."1".iterations`).

Example: python benchmarks/ground_only_curve.py --work /tmp/gocurve --threads 2 --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import csv
import json
import shutil
import time
from pathlib import Path

import yaml
from cli_runs import G2A, REPO, run

from g2a.config import normalize_stage_keys
from g2a.report import read_eval_csv
from g2a.workflow import stage_settings_dict


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--config", type=Path, default=REPO / "config" / "config.yaml")
    parser.add_argument("--work", type=Path, default=Path("/tmp/gocurve"))
    parser.add_argument("--frames", type=int, default=200, help="frames per height (default: %(default)s)")
    parser.add_argument("--iterations", type=int, default=None,
                        help="N1's training iterations (default: the config's stages.\"1\".iterations)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seeds", type=int, nargs="+", default=None,
                        help="synth.seed of each world to draw (default: the config's)")
    parser.add_argument("--keep-data", action="store_true", help="reuse a world's data and stores if present")
    parser.add_argument("--csv", type=Path, default=None, help="also write every world's eval rows here")
    args = parser.parse_args()
    args.work = args.work.resolve()  # the commands run in each world's folder: every path given them absolute
    if args.iterations is None:
        config = yaml.safe_load(args.config.read_text())
        normalize_stage_keys(config, args.config)  # `stages: {1: ...}` is stage "1"
        args.iterations = stage_settings_dict(config, 1)["iterations"]
    return args


def world_config(args: argparse.Namespace, work: Path, seed: int) -> tuple[Path, dict]:
    """Write the config of one world's run (its frame count and seed) into `work`; return its path and the data
    set's entry. The root stays `data/synth` (a synthetic data set's only root), relative to `work`, where the
    commands run."""
    config = yaml.safe_load(args.config.read_text())
    entry = config["datasets"]["synth"]
    entry["synth"].update(frames_per_height=args.frames, test_frames=0, workers=args.threads, seed=seed)
    entry.pop("test", None)
    model = config.get("model") or {}
    if model.get("weights_file"):  # a path relative to where the benchmark started, not to the world's folder
        model["weights_file"] = str(Path(model["weights_file"]).resolve())
    path = work / "config.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path, entry


def ground_only_curve(args: argparse.Namespace, seed: int) -> list[dict[str, str]]:
    """Draw world `seed`, train N1 on its 1 m frames and return the eval rows of every flight height."""
    work = args.work / f"seed{seed}"
    work.mkdir(parents=True, exist_ok=True)
    cfg, entry = world_config(args, work, seed)
    heights = [h for h in entry["heights"] if h["height"] > 1]
    ground = next(h for h in entry["heights"] if h["height"] == 1)["sequence"]
    stores = work / "frames"
    t0 = time.perf_counter()
    manifest = work / entry["root"] / "synth.json"
    if not (args.keep_data and manifest.is_file() and stores.is_dir()):
        shutil.rmtree(stores, ignore_errors=True)
        run(G2A + ["synth", "--config", cfg, "--force"], cwd=work)
        run(G2A + ["prepare", "--config", cfg, "--dataset", "synth", "--out", stores], cwd=work)
    summary = json.loads(manifest.read_text())
    checkpoint = work / "N1.pt"
    for stale in work.glob("N1.*"):
        stale.unlink()
    settings = json.dumps({**stage_settings_dict({}, 1), "iterations": args.iterations})
    run(G2A + ["train", "--config", cfg, "--stage", "N1", "--labelled", stores / f"{ground}.h5", "--settings",
               settings, "--out", checkpoint, "--threads", args.threads, "--device", "cpu", "--no-progress"], cwd=work)
    targets: list[object] = []
    for h in heights:
        targets += ["--target", f"{h['sequence']}:{h['height']}:{stores / (h['sequence'] + '.h5')}"]
    out = work / "eval_N1.csv"
    run(G2A + ["eval", "--config", cfg, "--checkpoint", checkpoint, *targets, "--out", out, "--threads",
               args.threads, "--device", "cpu", "--no-progress"], cwd=work)
    rows = read_eval_csv(out)
    rows.sort(key=lambda r: float(r["height"]))
    print(f"\nGround-only, world seed {seed} (N1 on {ground}, {args.iterations} it, {args.frames} frames/height), "
          f"total {time.perf_counter() - t0:.0f} s")
    print("class shares:", ", ".join(f"{k} {v:.3f}" for k, v in summary["class_shares"].items()))
    print_world(rows)
    return rows


def steps_of(mious: list[float]) -> list[float]:
    """Relative change from each height to the next."""
    return [mious[i] / mious[i - 1] - 1 for i in range(1, len(mious))]


def verdict(mious: list[float]) -> str:
    """The 2 -> 10 m drop, the range of the steps and whether the requirement holds."""
    steps = steps_of(mious)
    return (f"{mious[0]:.3f} -> {mious[-1]:.3f} ({mious[-1] / mious[0] - 1:+.1%}); "
            f"steps {min(steps):+.1%} .. {max(steps):+.1%}; monotone: {all(s < 0 for s in steps)}; "
            f"all |step| < 10%: {all(abs(s) < 0.10 for s in steps)}")


def print_world(rows: list[dict[str, str]]) -> None:
    """One world's curve with the IoU of every class."""
    iou_cols = [c for c in rows[0] if c.startswith("iou_")]
    print("height   mIoU    step  | " + " ".join(f"{c[4:9]:>6}" for c in iou_cols))
    mious = [float(r["miou"]) for r in rows]
    steps = ["", *(f"{v:+.1%}" for v in steps_of(mious))]
    for i, r in enumerate(rows):
        print(f"{float(r['height']):5.0f}   {mious[i]:.3f}  {steps[i]:>6} | "
              + " ".join(f"{float(r[c]):6.3f}" for c in iou_cols))
    print("2 -> 10 m:", verdict(mious))


def print_worlds(curves: dict[int, list[dict[str, str]]]) -> None:
    """The worlds' curves side by side, their mean curve and the steps of each."""
    seeds = list(curves)
    heights = [float(r["height"]) for r in curves[seeds[0]]]
    mious = {s: [float(r["miou"]) for r in rows] for s, rows in curves.items()}
    mean = [sum(mious[s][i] for s in seeds) / len(seeds) for i in range(len(heights))]
    print(f"\nGround-only over {len(seeds)} worlds (synth.seed {', '.join(map(str, seeds))})")
    print("height " + " ".join(f" seed{s:<3}" for s in seeds) + "    mean   step of the mean")
    steps = ["", *(f"{v:+.1%}" for v in steps_of(mean))]
    for i, h in enumerate(heights):
        print(f"{h:5.0f}  " + " ".join(f"{mious[s][i]:8.3f}" for s in seeds) + f"  {mean[i]:6.3f}  {steps[i]:>7}")
    for s in seeds:
        print(f"seed {s}: " + " ".join(f"{v:+.1%}" for v in steps_of(mious[s])) + f"  |  {verdict(mious[s])}")
    print("mean:  ", verdict(mean))


def write_csv(path: Path, curves: dict[int, list[dict[str, str]]]) -> None:
    """Every world's eval rows, with the world's seed in front."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = ["synth_seed", *next(iter(curves.values()))[0]]
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for seed, rows in curves.items():
            writer.writerows({"synth_seed": seed, **row} for row in rows)


def main() -> None:
    args = parse_args()
    seeds = args.seeds
    if seeds is None:
        seeds = [int(yaml.safe_load(args.config.read_text())["datasets"]["synth"]["synth"]["seed"])]
    curves = {seed: ground_only_curve(args, seed) for seed in seeds}
    if len(curves) > 1:
        print_worlds(curves)
    if args.csv is not None:
        write_csv(args.csv, curves)
        print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
