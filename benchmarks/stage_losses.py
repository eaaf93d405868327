"""The largest logged training loss of every stage of finished chains: the loss jumps the README cites.

A stage's curve (`N<i>.curve.csv`, written by `g2a train`) logs the mean loss over each window of
iterations; a jump (a class collapsing inside a stage) shows as one window far above the rest. Prints, per
chain folder, the largest window mean of each stage N_2 … N_n and where it is. With `--mean COLUMN`, each
stage's mean of that column over its logged windows instead (e.g. `loss_supervised`: how hard a stage's
labelled samples are to fit).

Example (the method's chain of three seeds and ema_teacher's of seed 0):
  python benchmarks/stage_losses.py results/synth/ours results/synth/seeds/1 results/synth/seeds/2 \
      results/synth/variants/ema_teacher
  python benchmarks/stage_losses.py results/synth/ours results/synth/variants/zoom_out --mean loss_supervised
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from g2a.train.curve import read_curve


def stage_curves(chain: Path) -> dict[int, Path]:
    """Stage i -> its curve CSV, for every N_i (i >= 2) of the chain folder."""
    found = {int(m.group(1)): path for path in chain.glob("N*.curve.csv")
             if (m := re.fullmatch(r"N(\d+)\.curve\.csv", path.name))}
    if not found:
        raise SystemExit(f"{chain}: no N<i>.curve.csv (give a chain folder such as results/synth/ours)")
    return {i: found[i] for i in sorted(found) if i >= 2}


def curve_rows(curve: Path) -> list[dict[str, str]]:
    """The logged windows of one stage's curve CSV (its provenance comment skipped)."""
    rows = read_curve(curve)
    if not rows:
        raise SystemExit(f"{curve}: no rows; delete it and rerun the stage")
    return rows


def largest_loss(curve: Path) -> tuple[float, int]:
    """(largest logged window mean loss, its iteration)."""
    best = max(curve_rows(curve), key=lambda row: float(row["loss"]))
    return float(best["loss"]), int(float(best["iteration"]))


def mean_of(curve: Path, column: str) -> float:
    """The mean of one column of a stage's curve over its logged windows."""
    rows = curve_rows(curve)
    if column not in rows[0]:
        raise SystemExit(f"{curve}: no column {column!r} (it has: {', '.join(rows[0])})")
    return sum(float(row[column]) for row in rows) / len(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("chains", nargs="+", type=Path, help="chain folders holding N<i>.curve.csv")
    parser.add_argument("--mean", metavar="COLUMN", help="print each stage's mean of this curve column instead")
    args = parser.parse_args()
    for chain in args.chains:
        if args.mean:
            means = {i: mean_of(path, args.mean) for i, path in stage_curves(chain).items()}
            cells = ", ".join(f"N{i} {value:.3f}" for i, value in means.items())
            print(f"{chain}: mean {args.mean} per stage, over the stages {sum(means.values()) / len(means):.3f}; "
                  f"{cells}")
            continue
        losses = {i: largest_loss(path) for i, path in stage_curves(chain).items()}
        top = max(losses, key=lambda i: losses[i][0])
        cells = ", ".join(f"N{i} {loss:.2f} (it {it})" for i, (loss, it) in losses.items())
        print(f"{chain}: largest {losses[top][0]:.2f} in N{top}; {cells}")


if __name__ == "__main__":
    main()
