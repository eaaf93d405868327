"""`g2a eval`: a checkpoint's mIoU on labelled frame stores (hashed with the eval rules)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING, Any

from g2a.commands.runtime import add_runtime, runtime
from g2a.errors import ConfigError

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


def register_eval(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("eval", help="evaluate a checkpoint on labelled frame stores -> CSV (a row per sequence)")
    add_config(p)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--target", action="append", required=True, metavar="SEQUENCE:HEIGHT:STORE",
                   help="a labelled frame store and its height ('nan' for random heights); repeatable")
    p.add_argument("--model-name", help="model column of the CSV (default: the checkpoint's stem)")
    p.add_argument("--out", required=True, help="CSV to write")
    add_runtime(p, "eval")
    p.set_defaults(func=run_eval)


def _eval_target(text: str) -> Any:
    """--target SEQUENCE:HEIGHT:STORE as an EvalTarget."""
    from g2a.evaluate import EvalTarget

    parts = text.split(":", 2)
    try:
        if len(parts) != 3:
            raise ValueError(text)
        return EvalTarget(parts[0], float(parts[1]), Path(parts[2]))
    except ValueError:
        raise ConfigError(f"--target {text!r} is not SEQUENCE:HEIGHT:STORE",
                          fix="e.g. --target uav05:5:results/synth/frames/uav05.h5 (HEIGHT 'nan' for random "
                              "heights)") from None


def run_eval(args: argparse.Namespace) -> int:
    from g2a.config import dataset_spec, load_config, schema_default
    from g2a.device import resolve_precision
    from g2a.evaluate import evaluate, write_eval_csv

    config = load_config(args.config)
    device = runtime(args, config)
    targets = [_eval_target(text) for text in args.target]
    checkpoint = Path(args.checkpoint)
    options = config.get("eval", {})
    precision = resolve_precision(options.get("amp"), device, key="eval.amp")
    dataset_classes = {name: dataset_spec(config, name).classes for name in config.get("datasets") or {}}
    rows = evaluate(checkpoint, targets, device=device,
                    batch_size=options.get("batch_size", schema_default("eval", "batch_size")),
                    precision=precision, progress=not args.no_progress, dataset_classes=dataset_classes)
    write_eval_csv(Path(args.out), rows, checkpoint, args.model_name or checkpoint.stem, targets, precision)
    for row in rows:
        print(f"{row['sequence']:>10}  {row['height']:>5}  mIoU {row['miou']:.4f}")
    return 0
