"""`g2a synth`: generate the synthetic AirSim-like street (hashed with the synth rule: provenance.RULE_SOURCES)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.commands.common import dataset_spec_of
from g2a.errors import ConfigError

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


def register_synth(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("synth", help="generate the synthetic AirSim-like street in the AirSim-Drone layout")
    add_config(p)
    p.add_argument("--dataset", default="synth", help="config data set to generate (default: %(default)s)")
    p.add_argument("--root", help="output folder (default: the data set's root; needed for a data set without a "
                                  "synth: block, whose root is for data of its own)")
    p.add_argument("--seed", type=int, help="override synth.seed")
    p.add_argument("--frames", type=int, help="override synth.frames_per_height")
    p.add_argument("--test-frames", type=int, help="override synth.test_frames")
    p.add_argument("--workers", type=int, help="override synth.workers (processes, one sequence each)")
    p.add_argument("--force", action="store_true", help="replace an existing data set at the root")
    p.set_defaults(func=run_synth)


def run_synth(args: argparse.Namespace) -> int:
    from g2a.synth import SynthOptions, generate

    spec = dataset_spec_of(args)
    if "synth" not in spec.extra and not args.root:  # its root holds real data (or will): not ours to replace
        raise ConfigError(f"data set {spec.name!r} has no synth: block, so its root {spec.root} is for data of its "
                          "own, not for the generator", fix="generate a data set with a synth: block (the default: "
                          "--dataset synth), or give --root for a folder of its own")
    options = SynthOptions.from_config(spec.extra.get("synth", {}))
    overrides = {"seed": args.seed, "frames_per_height": args.frames, "test_frames": args.test_frames,
                 "workers": args.workers}
    options = options.replace(**{k: v for k, v in overrides.items() if v is not None})
    options.check_renders(spec)  # --test-frames 0 as the config's check refuses test_frames: 0
    root = Path(args.root) if args.root else spec.root
    summary = generate(root, spec, options, force=args.force)
    print(json.dumps(summary, indent=2))
    return 0
