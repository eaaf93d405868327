"""Class pixel shares of label maps: what the generator's manifest and `g2a inspect` report, one definition."""

from __future__ import annotations

import numpy as np


def pixel_shares(counts: np.ndarray, num_classes: int) -> tuple[np.ndarray, float]:
    """Each class's share of the labelled pixels, and the share of all pixels that are none of the classes
    (ignored), from per-id pixel counts (ids >= num_classes are ignored); zeros where nothing is counted."""
    counts = np.asarray(counts, dtype=np.float64)
    classes = counts[:num_classes]
    labelled, total = float(classes.sum()), float(counts.sum())
    shares = classes / labelled if labelled else np.zeros(num_classes)
    return shares, ((total - labelled) / total if total else 0.0)
