"""What the subcommands share: how a command is registered, and the data set its options name."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from g2a.data.spec import DatasetSpec

AddConfig = Callable[[argparse.ArgumentParser], None]


def dataset_spec_of(args: argparse.Namespace) -> DatasetSpec:
    """The data set named by --dataset, as --config describes it."""
    from g2a.config import dataset_spec, load_config

    return dataset_spec(load_config(args.config), args.dataset)
