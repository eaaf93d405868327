"""The options of the commands that run a network (train, pseudolabel, eval): threads, device, progress bar."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import torch


def add_runtime(parser: argparse.ArgumentParser, kind: str) -> None:
    """--threads (default: the schema's threads.<kind>, as the workflow's rule of that kind), --device and
    --no-progress."""
    parser.add_argument("--threads", type=int, help=f"torch CPU threads (= the job's cores; under torchrun shared by "
                                                    f"the processes; default: the schema's threads.{kind})")
    parser.set_defaults(threads_kind=kind)
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N (default: the config's device)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def runtime(args: argparse.Namespace, config: dict, processes: int = 1) -> torch.device:
    """Set the thread count (the job's threads shared by its `processes`) and resolve the device."""
    from g2a.config import default_threads
    from g2a.device import resolve_device, set_threads

    threads = args.threads if args.threads is not None else default_threads()[args.threads_kind]
    set_threads(max(1, threads // processes))
    return resolve_device(args.device or config.get("device", "auto"))
