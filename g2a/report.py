"""Tables and plots of evaluation CSVs: mIoU against height, mean/std over heights, RAI."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from g2a.errors import DataError
from g2a.io import atomic_path
from g2a.metrics import rai


def read_eval_csv(path: Path) -> list[dict[str, str]]:
    """Rows of an eval CSV (its `#` provenance line skipped)."""
    try:
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    except FileNotFoundError:
        raise DataError("no such eval CSV", path=path, fix="build it first: snakemake writes it (g2a eval)") from None
    if not rows or not {"sequence", "height", "miou"} <= set(rows[0]):
        raise DataError("not an eval CSV (no sequence, height and miou rows)", path=path,
                        fix="give a CSV that `g2a eval` wrote, or delete it and let snakemake rebuild it")
    return rows


def miou_by_sequence(rows: list[dict[str, str]]) -> dict[str, tuple[float, float]]:
    """sequence -> (height, mIoU)."""
    return {r["sequence"]: (float(r["height"] or "nan"), float(r["miou"])) for r in rows}


def summary_table(evals: dict[str, Path]) -> list[dict[str, object]]:
    """A row per model: mIoU per sequence, mean and std over the flight heights, and the RAI of that mean
    against the first model's (the paper's "mean RAI": 0.599 vs 0.496 -> +20.8 %), as `g2a.paper` does."""
    results = {name: miou_by_sequence(read_eval_csv(path)) for name, path in evals.items()}
    baseline_name = next(iter(results))
    baseline = results[baseline_name]
    table = []
    for name, values in results.items():
        row: dict[str, object] = {"model": name}
        flight = [m for h, m in values.values() if not math.isnan(h)]
        row.update({seq: m for seq, (_, m) in values.items()})
        mean = row["mean"] = float(np.mean(flight))
        row["std"] = float(np.std(flight))
        reference = [m for s, (h, m) in baseline.items() if not math.isnan(h)]
        row[f"rai_vs_{baseline_name}"] = rai(mean, float(np.mean(reference)))
        table.append(row)
    return table


def write_table(path: Path, table: list[dict[str, object]]) -> None:
    """The table as CSV, floats to 6 decimals (the eval CSVs' own). Rows keep full precision until here and
    `markdown_table`, so each rounds once: rounding to 4 first, then to 3, turned 0.39447 into 0.395."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows({k: round(v, 6) if isinstance(v, float) else v for k, v in row.items()} for row in table)


def markdown_table(table: list[dict[str, object]]) -> str:
    """The summary table as Markdown (for the README and the report)."""
    columns = list(table[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in table:
        cells = [f"{v:.3f}" if isinstance(v, float) else str(v) for v in (row.get(c, "") for c in columns)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot_miou_vs_height(evals: dict[str, Path], out: Path) -> None:
    """One line per model: mIoU of each flight height (the random-height test sequence is left out)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(6, 4), dpi=120)
    for name, path in evals.items():
        points = sorted((h, m) for h, m in miou_by_sequence(read_eval_csv(path)).values() if not math.isnan(h))
        axis.plot([p[0] for p in points], [p[1] for p in points], marker="o", label=name)
    axis.set_xlabel("flight height (m)")
    axis.set_ylabel("mIoU")
    axis.grid(alpha=0.3)
    axis.legend()
    figure.tight_layout()
    with atomic_path(out) as tmp:
        figure.savefig(tmp, format="png")
    plt.close(figure)
