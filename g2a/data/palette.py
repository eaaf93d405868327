"""Colourise label maps with a data set's palette (class id -> RGB; the ignore index is black)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

IGNORE_COLOUR = (0, 0, 0)


def lookup_table(palette: Sequence[Sequence[int]], ignore_index: int) -> np.ndarray:
    """A (256, 3) uint8 table: row k is class k's colour; the ignore index and unknown ids are black."""
    if len(palette) > 256:
        raise ValueError(f"a palette of {len(palette)} colours does not fit uint8 label ids")
    table = np.zeros((256, 3), dtype=np.uint8)
    if len(palette):
        table[: len(palette)] = np.asarray(palette, dtype=np.uint8).reshape(len(palette), 3)
    if 0 <= ignore_index < 256:
        table[ignore_index] = IGNORE_COLOUR
    return table


def colorize(label: np.ndarray, palette: Sequence[Sequence[int]], ignore_index: int) -> np.ndarray:
    """An (..., H, W) label map of class ids as an (..., H, W, 3) uint8 colour image."""
    label = np.asarray(label)
    if label.dtype != np.uint8:
        if label.size and (label.min() < 0 or label.max() > 255):
            raise ValueError("label ids must lie in 0..255")
        label = label.astype(np.uint8)
    return lookup_table(palette, ignore_index)[label]
