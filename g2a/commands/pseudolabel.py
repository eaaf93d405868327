"""`g2a pseudolabel`: label frame stores with a checkpoint (hashed with the pseudolabel rules)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.commands.runtime import add_runtime, runtime

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


def _threshold(text: str) -> float | str:
    """--confidence's value: a number, or 'none' (no threshold, whatever the config says)."""
    return "none" if text.lower() == "none" else float(text)


def register_pseudolabel(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("pseudolabel", help="label frame stores with a checkpoint (X_i = N_{i-1}(U_i))")
    add_config(p)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--frames", action="append", required=True, help="frame store to label (repeatable)")
    p.add_argument("--height", type=float, action="append", required=True,
                   help="height of those frames in metres (one per --frames)")
    p.add_argument("--out", action="append", required=True, help="label shard to write (one per --frames)")
    p.add_argument("--confidence", type=_threshold,
                   help="pixels whose top softmax score is below this become ignore; 'none': no threshold "
                        "(default: pseudolabel.confidence)")
    p.add_argument("--scales", type=float, nargs="+", metavar="FACTOR",
                   help="label with the softmax averaged over the frame rescaled by each factor "
                        "(default: pseudolabel.scales, [1.0])")
    p.add_argument("--hflip", action=argparse.BooleanOptionalAction, default=None,
                   help="also average over the mirrored frame (default: pseudolabel.hflip, off)")
    add_runtime(p, "pseudolabel")
    p.set_defaults(func=run_pseudolabel)


def run_pseudolabel(args: argparse.Namespace) -> int:
    from g2a.config import load_config, schema_default
    from g2a.errors import G2AError
    from g2a.pseudolabel import pseudolabel

    if not len(args.frames) == len(args.height) == len(args.out):
        raise G2AError("give one --height and one --out for each --frames",
                       fix="repeat the three together, e.g. --frames X3.h5 --height 3 --out X3_by_N2.h5")
    config = load_config(args.config)
    options = config.get("pseudolabel", {})
    confidence = args.confidence if args.confidence is not None else options.get("confidence")
    confidence = None if confidence == "none" else confidence
    scales = args.scales if args.scales is not None else options.get("scales", [1.0])
    hflip = args.hflip if args.hflip is not None else bool(options.get("hflip", False))
    device = runtime(args, config)
    for frames, height, out in zip(args.frames, args.height, args.out, strict=True):
        written = pseudolabel(Path(args.checkpoint), Path(frames), Path(out), height=height, device=device,
                              batch_size=options.get("batch_size", schema_default("pseudolabel", "batch_size")),
                              confidence=confidence,
                              amp=options.get("amp"), scales=scales, hflip=hflip, progress=not args.no_progress)
        print(f"wrote {written}")
    return 0
