"""`g2a eval-shards`: how right label shards are (hashed with the pseudo-label quality table)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.commands.common import dataset_spec_of
from g2a.errors import G2AError

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


def register_eval_shards(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("eval-shards", help="how right label shards are: their mIoU against the frames' true labels")
    add_config(p)
    p.add_argument("--dataset", required=True, help="data set of the shards (its class names head the columns)")
    p.add_argument("--shard", action="append", required=True, help="a label shard X<i>_by_N<j>.h5; repeatable")
    p.add_argument("--out", required=True, help="CSV to write: a row per shard")
    p.add_argument("--markdown", help="also write a table per height (X_i by N_(i-1) against X_i by N_i) here")
    p.set_defaults(func=run_eval_shards)


def run_eval_shards(args: argparse.Namespace) -> int:
    from g2a.evaluate import SHARD_NAME, evaluate_shard, pseudolabel_quality_table, write_shard_quality_csv
    from g2a.io import atomic_path
    from g2a.report import markdown_table

    spec = dataset_spec_of(args)
    classes, shards = spec.classes, [Path(shard) for shard in args.shard]
    if args.markdown:  # the walk of a chain's labels reads the stages from the names: check them before the work
        for shard in shards:
            if not SHARD_NAME.fullmatch(shard.stem):
                raise G2AError("--markdown walks a chain's shards by their names, X<i>_by_N<j>.h5, and this one "
                               "is not named so", path=shard, fix="leave out --markdown, or give a chain's shards")
    rows = [evaluate_shard(shard, classes, spec.name) for shard in shards]
    write_shard_quality_csv(Path(args.out), rows, shards, spec.name, classes)
    for row in rows:
        print(f"{row['shard']:>12}  {row['height']:>5}  mIoU {row['miou']:.4f}  coverage {row['coverage']:.3f}")
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(markdown_table(pseudolabel_quality_table(rows)))
    return 0
