"""`g2a inspect`: a data set's frame counts, class shares and montage (hashed with the inspect rule)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.commands.common import dataset_spec_of

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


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
    spec = dataset_spec_of(args)
    montage = Path(args.montage) if args.montage else Path(config["results"]) / spec.name / "inspect" / "montage.png"
    report = inspect_dataset(spec, montage)
    print(format_report(report))
    if args.json_path:
        from g2a.io import atomic_path

        with atomic_path(args.json_path) as tmp:
            tmp.write_text(json.dumps(report, indent=2))
    return 0
