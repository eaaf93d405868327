"""Tables and plots of evaluation CSVs: mIoU against height, mean/std over heights, RAI."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping
from pathlib import Path

from g2a.errors import DataError
from g2a.io import atomic_path
from g2a.provenance import provenance_line

_EVAL_TEXT_COLUMNS = ("model", "sequence")  # every other column of an eval CSV is a number (empty: none)


def read_eval_csv(path: Path) -> list[dict[str, str]]:
    """Rows of an eval CSV (its `#` provenance line skipped), every cell checked: a damaged or foreign file is
    one DataError naming it."""
    damaged = "delete it and let snakemake rebuild it (g2a eval writes it)"
    try:
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(line for line in handle if not line.startswith("#")))
    except FileNotFoundError:
        raise DataError("no such eval CSV", path=path, fix="build it first: snakemake writes it (g2a eval)") from None
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DataError(f"cannot read it as an eval CSV ({type(error).__name__})", path=path,
                        fix=f"give a CSV that `g2a eval` wrote, or {damaged}") from None
    if not rows or not {"sequence", "height", "miou"} <= set(rows[0]):
        raise DataError("not an eval CSV (no sequence, height and miou rows)", path=path,
                        fix="give a CSV that `g2a eval` wrote, or delete it and let snakemake rebuild it")
    for number, row in enumerate(rows, start=2):  # line numbers below the header
        if None in row or None in row.values():
            raise DataError(f"row {number} has {'more' if None in row else 'fewer'} cells than the header: the file "
                            "is truncated or damaged", path=path, fix=damaged)
        for key, value in row.items():
            if key not in _EVAL_TEXT_COLUMNS and value:
                try:
                    float(value)
                except ValueError:
                    raise DataError(f"row {number}: {key} is {value!r}, not a number", path=path, fix=damaged) \
                        from None
    return rows


def row_height(row: Mapping[str, str]) -> float:
    """An eval CSV row's height: NaN for the random-height test sequence (its height cell empty or nan)."""
    return float(row["height"] or "nan")


def summary_table(evals: dict[str, Path]) -> list[dict[str, object]]:
    """A row per model: mIoU per sequence, mean and std over the flight heights, and the RAI of that mean
    against the first model's (the paper's "mean RAI": 0.599 vs 0.496 -> +20.8 %), from `g2a.paper`'s main
    table of one seed (one place for the means and the RAI)."""
    from g2a.paper import main_table_of, read_scores

    scores = {name: read_scores([path]) for name, path in evals.items()}
    reference = next(iter(scores))
    table: list[dict[str, object]] = []
    for (name, s), main_row in zip(scores.items(), main_table_of(scores, reference), strict=True):
        row: dict[str, object] = {"model": name}
        row.update({sequence: float(m) for sequence, m in zip(s.sequences, s.miou[0], strict=True)})
        row.update({"mean": main_row["mean"], "std": main_row["std_over_heights"],
                    f"rai_vs_{reference}": main_row["rai_mean"]})
        table.append(row)
    return table


def write_table(path: Path, table: list[dict[str, object]], provenance: dict[str, str] | None = None) -> None:
    """The table as CSV, floats to 6 decimals (the eval CSVs' own), after a first `#` line recording the
    `provenance` if given (read with comment='#'). Rows keep full precision until here and `markdown_table`,
    so each rounds once: rounding to 4 first, then to 3, turned 0.39447 into 0.395."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        if provenance is not None:
            handle.write(provenance_line(provenance))
        writer = csv.DictWriter(handle, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows({k: round(v, 6) if isinstance(v, float) else v for k, v in row.items()} for row in table)


def markdown_table(table: list[dict[str, object]]) -> str:
    """The summary table as Markdown (for the README and the report); a float to 3 decimals, NaN as NO_VALUE
    (a seeds' spread of one seed, the RAI of a class Ground-only never finds)."""
    columns = list(table[0])
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in table:
        cells = [_cell(v) for v in (row.get(c, "") for c in columns)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


NO_VALUE = "—"  # a table cell without a number: NaN (no such height, an undefined RAI) or a claim with no paper side


def _cell(value: object) -> str:
    if isinstance(value, float):
        return NO_VALUE if math.isnan(value) else f"{value:.3f}"
    return str(value)
