"""`g2a provenance`, `g2a archive` and `g2a readme`: tools around the results, no rule's outputs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig



def register_provenance(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("provenance", help="print what made an output, back to the raw data")
    p.add_argument("file", help="an output of g2a: a frame store, label shard, checkpoint, eval, table or curve "
                                "CSV, figure PNG or inspect summary JSON")
    p.add_argument("--verify", action="store_true",
                   help="recompute each frame store's and shard's content hash from its arrays (reads them whole) "
                        "rather than trust the hash the file records")
    p.set_defaults(func=run_provenance)


def run_provenance(args: argparse.Namespace) -> int:
    from g2a.trace import trace

    print("\n".join(trace(Path(args.file), verify=args.verify)))
    return 0


def register_archive(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("archive", help="keep a run's scores, job times, tables and checkpoint provenance in a "
                                       "folder laid out as results/ (for docs/make_tables.sh's G2A_RUNS)")
    p.add_argument("--results", default="results", help="the results folder (default: %(default)s)")
    p.add_argument("--to", required=True, help="archive folder; files go to TO/results/, merged with earlier runs")
    p.add_argument("--keep-archived", action="store_true",
                   help="where a file is archived with other contents (a job rerun as a dependency: another "
                        "timing or code version), keep the archived one instead of stopping")
    p.set_defaults(func=run_archive)


def run_archive(args: argparse.Namespace) -> int:
    from g2a.archive import archive_results

    summary = archive_results(Path(args.results), Path(args.to), keep_archived=args.keep_archived)
    print(json.dumps({**summary.as_dict(), "archive": str(Path(args.to) / "results")}))
    return 0


def register_readme(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("readme", help="refill a page's `<!-- include: FILE -->` blocks from result files")
    p.add_argument("page", help="the Markdown page, e.g. README.md")
    p.set_defaults(func=run_readme)


def run_readme(args: argparse.Namespace) -> int:
    from g2a.readme import update_page

    for path in update_page(Path(args.page)):
        print(f"{args.page}: included {path}")
    return 0
