"""A stage's training curve: a CSV row every LOG_EVERY iterations (and at the last), beside its checkpoint.

Besides the losses, λ and the learning rate, a row holds how the stage ran: `images_per_s` over its window,
`seconds` of training so far over every attempt, `attempt` (1, then 2 after one resume from a saved state,
...) and `earlier_attempts_seconds`, the training time of the attempts before this row's, each up to its last
saved state (what a resume carried over). These timing columns differ between runs of the same stage; the
others do not, a resumed stage's included.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping
from pathlib import Path

from g2a.io import atomic_path
from g2a.provenance import provenance_line

LOG_EVERY = 10
CURVE_TIMING_FIELDS = ("images_per_s", "seconds", "attempt", "earlier_attempts_seconds")
CURVE_FIELDS = ("iteration", "loss", "loss_supervised", "loss_unlabelled", "lambda", "lr", *CURVE_TIMING_FIELDS)


def write_curve(path: Path, rows: Iterable[Mapping[str, float]], provenance: Mapping[str, str] | None = None) -> None:
    """Write the curve CSV atomically, a first `# g2a provenance:` line recording where it came from."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        if provenance:
            handle.write(provenance_line(provenance))
        writer = csv.DictWriter(handle, fieldnames=CURVE_FIELDS)
        writer.writeheader()
        writer.writerows(rows)


def read_curve(path: Path) -> list[dict[str, str]]:
    """The rows of a curve CSV (comment lines skipped)."""
    with path.open(newline="") as handle:
        return list(csv.DictReader(line for line in handle if not line.startswith("#")))


def untimed(rows: Iterable[Mapping[str, str]]) -> list[dict[str, str]]:
    """The rows without their timing columns: what two runs of the same stage agree on."""
    return [{k: v for k, v in row.items() if k not in CURVE_TIMING_FIELDS} for row in rows]


def earlier_attempts_seconds(path: Path) -> float:
    """Training seconds of a resumed stage's attempts before its last, from its curve's last row (0 for a stage
    that ran in one attempt, or a curve written before the column existed)."""
    rows = read_curve(path)
    return float(rows[-1].get("earlier_attempts_seconds") or 0.0) if rows else 0.0
