"""`g2a prepare`: frame lists to HDF5 frame stores (hashed with the prepare rule)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.commands.common import dataset_spec_of

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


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

    spec = dataset_spec_of(args)
    names = args.lists or [fl.name for fl in spec.frame_lists()]
    for name in names:
        path = prepare_list(spec, spec.frame_list(name), Path(args.out) / f"{name}.h5")
        print(f"wrote {path}")
    return 0
