"""`g2a plot`: the mIoU-vs-height plot and summary table of eval CSVs (hashed with the tables)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.errors import G2AError

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig


def register_plot(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("plot", help="mIoU-vs-height plot and summary table of eval CSVs")
    p.add_argument("--eval", action="append", required=True, metavar="NAME=CSV",
                   help="a model's eval CSV; the first is the baseline of the RAI column; repeatable")
    p.add_argument("--plot", required=True, help="PNG to write")
    p.add_argument("--table", required=True, help="summary CSV to write")
    p.add_argument("--markdown", help="also write the summary as a Markdown table here")
    p.set_defaults(func=run_plot)


def run_plot(args: argparse.Namespace) -> int:
    from g2a.figures import plot_runs_vs_height
    from g2a.io import atomic_path
    from g2a.paper import Runs
    from g2a.provenance import table_provenance
    from g2a.report import markdown_table, summary_table, write_table

    evals = {}
    for text in args.eval:
        name, sep, path = text.partition("=")
        if not sep or not name or not path:
            raise G2AError(f"--eval {text!r} is not NAME=CSV", fix="name each eval CSV: --eval Ground-only=CSV")
        evals[name] = Path(path)
    table = summary_table(evals)
    provenance = table_provenance({"kind": "plot", "eval": args.eval}, list(evals.values()))
    write_table(Path(args.table), table, provenance)
    plot_runs_vs_height([Runs(name, (path,)) for name, path in evals.items()], Path(args.plot),
                        provenance=provenance)
    text = markdown_table(table)
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(text)
    print(text, end="")
    return 0
