"""The spread of one stage of a finished chain: retrain stage N_i from the chain's own inputs (Ψ_i's shards,
U_i, N_{i-1}) under several train seeds and settings, evaluate each at the chosen heights, print the mean
and spread of mIoU and of every class's IoU per setting.

It answers "is this stage's result the method or the seed?": a chain's single run cannot tell a setting's
effect from one seed's luck, and a small class (Car, about 1 % of the pixels) may collapse in one stage.
Reads the chain's files in `--workdir` (a checkout whose results/ holds the chain, e.g. after
`snakemake results/synth/eval_N10.csv`) with the effective config the workflow froze there; writes only
below `--out`. About 75 s a MixView training and 40 s without on 2 idle cores at the defaults.

Example (stage 5 of the main chain, MixView on and off, four seeds):
  python benchmarks/stage_spread.py --workdir . --stage 5 --seeds 0 1 2 3 \
      --setting 'paper={}' --setting 'no_mixview={"unlabelled_loss": "none"}'
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import time
from pathlib import Path
from typing import Any

from cli_runs import G2A, run

from g2a.config import dataset_spec, load_config
from g2a.report import read_eval_csv
from g2a.train.settings import stage_settings
from g2a.workflow import Chain


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--workdir", type=Path, default=Path("."), help="checkout holding results/ of the chain")
    parser.add_argument("--dataset", default="synth")
    parser.add_argument("--chain", default="ours", help="ours, ablations/<name>, variants/<name> (+ /seeds/<s>)")
    parser.add_argument("--stage", type=int, required=True, help="stage i >= 2 to retrain")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--setting", action="append", default=[], metavar="NAME=JSON",
                        help="train overrides on top of the chain's stage settings; repeatable (default: paper={})")
    parser.add_argument("--heights", type=float, nargs="*", default=None,
                        help="evaluation heights (default: the stage's height and the chain's top height)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("/tmp/stage_spread"))
    parser.add_argument("--csv", type=Path, default=None, help="also write every run's eval rows here")
    return parser.parse_args()


def parse_settings(items: list[str]) -> dict[str, dict[str, Any]]:
    """NAME=JSON pairs, in order."""
    settings: dict[str, dict[str, Any]] = {}
    for item in items or ["paper={}"]:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise SystemExit(f"--setting {item!r}: expected NAME=JSON, "
                             "e.g. no_mixview='{\"unlabelled_loss\": \"none\"}'")
        settings[name] = json.loads(text)
    return settings


def train_and_eval(args: argparse.Namespace, chain: Chain, config_path: Path, settings: dict[str, Any],
                   out: Path, targets: list[tuple[str, float, Path]]) -> list[dict[str, str]]:
    """Retrain stage i with `settings` into `out`, evaluate it at `targets`, return its eval rows."""
    i = args.stage
    out.mkdir(parents=True, exist_ok=True)
    for stale in out.glob(f"N{i}.*"):
        stale.unlink()
    stage = stage_settings(settings)  # validated here, before a training starts
    labelled = [a for store, shard in chain.psi(i) for a in ("--labelled", f"{store}={shard}" if shard else store)]
    init = ["--init", chain.checkpoint(i - 1)] if stage.init == "warm" else []
    unlabelled = ["--unlabelled", chain.train_frames(i)] if stage.uses_unlabelled else []
    checkpoint = out / f"N{i}.pt"
    run(G2A + ["train", "--config", config_path, "--stage", f"N{i}", *labelled, *unlabelled, *init,
               "--settings", json.dumps(settings), "--out", checkpoint, "--state", out / f"N{i}.state",
               "--threads", args.threads, "--device", "cpu", "--no-progress"], args.workdir)
    eval_csv = out / f"eval_N{i}.csv"
    target_args = [a for s, h, p in targets for a in ("--target", f"{s}:{h:g}:{p}")]
    run(G2A + ["eval", "--config", config_path, "--checkpoint", checkpoint, *target_args, "--out", eval_csv,
               "--threads", args.threads, "--device", "cpu", "--no-progress"], args.workdir)
    return read_eval_csv(eval_csv)


def spread(values: list[float]) -> str:
    """'mean ± std (min..max)' of one setting's seeds."""
    std = statistics.stdev(values) if len(values) > 1 else float("nan")  # one seed has no spread
    return f"{statistics.mean(values):.3f} ± {std:.3f} ({min(values):.3f}..{max(values):.3f})"


def print_summary(results: dict[str, dict[int, list[dict[str, str]]]]) -> None:
    """Per setting and height: mIoU and each class's IoU over the seeds."""
    first = next(iter(next(iter(results.values())).values()))
    columns = ["miou", *(c for c in first[0] if c.startswith("iou_"))]
    for name, by_seed in results.items():
        seeds = list(by_seed)
        print(f"\n{name} (seeds {', '.join(map(str, seeds))})")
        for r, row in enumerate(first):
            print(f"  {row['sequence']} ({float(row['height']):g} m)")
            for column in columns:
                values = [float(by_seed[s][r][column]) for s in seeds]
                print(f"    {column:<14} {spread(values)}   " + " ".join(f"{v:.3f}" for v in values))


def main() -> None:
    args = parse_args()
    workdir = args.workdir.resolve()
    args.workdir = workdir
    config_path = workdir / "results" / ".config" / "effective.yaml"
    if not config_path.is_file():
        raise SystemExit(f"{config_path} not found: run the chain with snakemake in {workdir} first")
    config = load_config(config_path)
    chain = Chain.from_config(dataset_spec(config, args.dataset, workdir), Path("results"), config, args.chain)
    if args.stage < 2:
        raise SystemExit("--stage must be 2 or more (stage 1 is Ground-only: use ground_only_curve.py)")
    heights = args.heights if args.heights else [chain.height(args.stage).height, chain.heights[-1].height]
    targets = [t for t in chain.eval_targets() if t[1] in set(heights)]
    base = chain.settings(config, args.stage)
    results: dict[str, dict[int, list[dict[str, str]]]] = {}
    t0 = time.perf_counter()
    for name, overrides in parse_settings(args.setting).items():
        results[name] = {}
        for seed in args.seeds:
            settings = {**base, **overrides, "seed": seed}
            results[name][seed] = train_and_eval(args, chain, config_path, settings,
                                                 args.out / name / f"seed{seed}", targets)
    print(f"\nstage N{args.stage} of chain {args.chain} in {workdir}, {base['iterations']} iterations; "
          f"total {time.perf_counter() - t0:.0f} s")
    print_summary(results)
    if args.csv is not None:
        args.csv.parent.mkdir(parents=True, exist_ok=True)
        with args.csv.open("w", newline="") as f:
            rows = [{"setting": n, "seed": s, **row} for n, by in results.items() for s, rs in by.items() for row in rs]
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
        print(f"wrote {args.csv}")


if __name__ == "__main__":
    main()
