"""The `g2a` command line: one subcommand per pipeline stage."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from g2a.errors import G2AError

# the options naming what a command writes: checked before its work, so that hours of training or labelling are
# not lost to an output path that cannot be written (a directory, a path under a file, a folder without access)
OUTPUT_FILES = {"train": ("out", "curve", "state"), "pseudolabel": ("out",), "eval": ("out",),
                "eval-shards": ("out", "markdown"), "plot": ("plot", "table", "markdown"),
                "paper": ("csv", "markdown", "plot"), "inspect": ("montage", "json_path")}
OUTPUT_FOLDERS = {"prepare": ("out",), "archive": ("to",), "synth": ("root",)}


def check_outputs(args: argparse.Namespace) -> None:
    """G2AError naming the first output of the command that cannot be written."""
    from g2a.io import check_output_folder, check_output_path

    for names, check in ((OUTPUT_FILES, check_output_path), (OUTPUT_FOLDERS, check_output_folder)):
        for name in names.get(args.command, ()):
            value = getattr(args, name, None)
            for path in value if isinstance(value, list) else [value]:
                if path:
                    check(path)


def _add_config(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", default="config/config.yaml", help="YAML config (default: %(default)s)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand registered."""
    from g2a import commands  # local: keeps `g2a --help` fast

    parser = argparse.ArgumentParser(prog="g2a", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for register in commands.REGISTRY:
        register(sub, _add_config)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the `g2a` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    from g2a.provenance import freeze_code_identity

    freeze_code_identity()  # what a job's outputs record is the code it started with
    try:
        check_outputs(args)
        status = args.func(args)
    except G2AError as error:
        print(f"g2a {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"g2a {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


if __name__ == "__main__":
    sys.exit(main())
