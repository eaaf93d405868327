"""Subcommands of the `g2a` CLI: thin argument parsing around functions of the package."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path

AddConfig = Callable[[argparse.ArgumentParser], None]


def _spec(args: argparse.Namespace):
    from g2a.config import dataset_spec, load_config

    return dataset_spec(load_config(args.config), args.dataset)


# --- synth ---------------------------------------------------------------------------------------------
def register_synth(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("synth", help="generate the synthetic AirSim-like street in the AirSim-Drone layout")
    add_config(p)
    p.add_argument("--dataset", default="synth", help="config data set to generate (default: %(default)s)")
    p.add_argument("--root", help="output folder (default: the data set's root)")
    p.add_argument("--seed", type=int, help="override synth.seed")
    p.add_argument("--frames", type=int, help="override synth.frames_per_height")
    p.add_argument("--test-frames", type=int, help="override synth.test_frames")
    p.add_argument("--workers", type=int, help="override synth.workers (processes, one sequence each)")
    p.add_argument("--force", action="store_true", help="replace an existing data set at the root")
    p.set_defaults(func=run_synth)


def run_synth(args: argparse.Namespace) -> int:
    from g2a.synth import SynthOptions, generate

    spec = _spec(args)
    options = SynthOptions.from_config(spec.extra.get("synth", {}))
    overrides = {"seed": args.seed, "frames_per_height": args.frames, "test_frames": args.test_frames,
                 "workers": args.workers}
    options = options.replace(**{k: v for k, v in overrides.items() if v is not None})
    root = Path(args.root) if args.root else spec.root
    summary = generate(root, spec, options, force=args.force)
    print(json.dumps(summary, indent=2))
    return 0


# --- prepare -------------------------------------------------------------------------------------------
def register_prepare(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("prepare", help="decode, resize and store frame lists as HDF5 frame stores")
    add_config(p)
    p.add_argument("--dataset", required=True, help="config data set")
    p.add_argument("--list", dest="lists", action="append", metavar="NAME",
                   help="frame list to prepare (repeatable; default: every list of the data set)")
    p.add_argument("--out", required=True, help="output folder of the stores (<out>/<list>.h5)")
    p.set_defaults(func=run_prepare)


def run_prepare(args: argparse.Namespace) -> int:
    from g2a.data.prepare import prepare_list

    spec = _spec(args)
    names = args.lists or [fl.name for fl in spec.frame_lists()]
    for name in names:
        path = prepare_list(spec, spec.frame_list(name), Path(args.out) / f"{name}.h5")
        print(f"wrote {path}")
    return 0


# --- inspect -------------------------------------------------------------------------------------------
def register_inspect(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("inspect", help="frame counts, class shares per height and a montage PNG")
    add_config(p)
    p.add_argument("dataset", help="config data set")
    p.add_argument("--montage", help="montage PNG path (default: results/<dataset>/inspect/montage.png)")
    p.add_argument("--json", dest="json_path", help="also write the summary as JSON here")
    p.set_defaults(func=run_inspect)


def run_inspect(args: argparse.Namespace) -> int:
    from g2a.config import load_config
    from g2a.data.inspect import format_report, inspect_dataset

    config = load_config(args.config)
    spec = _spec(args)
    montage = Path(args.montage) if args.montage else Path(config["results"]) / spec.name / "inspect" / "montage.png"
    report = inspect_dataset(spec, montage)
    print(format_report(report))
    if args.json_path:
        Path(args.json_path).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json_path).write_text(json.dumps(report, indent=2))
    return 0


REGISTRY = [register_synth, register_prepare, register_inspect]
