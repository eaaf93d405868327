"""The paper's tables (Sec. V) from evaluation CSVs: main table, generalisation, adaptability to the maximum
height, progression, ablations and per-class IoU; each a list of rows, written as CSV and Markdown.

RAI is the paper's (Appendix): (Acc1 - Acc2) / Acc2 against Ground-only. As in the paper's text ("a mean of
0.599 ... 20.8 % improvement from Ground-only of 0.496"), the mean RAI compares the means over heights.
With several seeds, each number is the mean over seeds and `*_seed_std` is its spread. Every std, over heights
or seeds, is the sample std (`sample_std`), as the paper's Table 3 gives it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from g2a.errors import ConfigError, DataError
from g2a.metrics import rai
from g2a.report import read_eval_csv, row_height

Row = dict[str, object]


@dataclass(frozen=True)
class Runs:
    """One method's evaluations of its final model: one eval CSV per seed."""

    name: str
    csvs: tuple[Path, ...]


@dataclass(frozen=True)
class Scores:
    """mIoU of one method per sequence and seed (seeds x sequences), and the sequences' heights."""

    sequences: tuple[str, ...]
    heights: tuple[float, ...]  # NaN for the random-height test sequence
    miou: np.ndarray  # (seeds, sequences)

    @property
    def flight(self) -> list[int]:
        """Columns of the fixed-height sequences."""
        return [k for k, h in enumerate(self.heights) if not math.isnan(h)]

    @property
    def test(self) -> list[int]:
        return [k for k, h in enumerate(self.heights) if math.isnan(h)]

    def height_means(self) -> np.ndarray:
        """Mean over seeds of the mIoU at each flight height (in `flight`'s order)."""
        return self.miou[:, self.flight].mean(axis=0)

    def mean_over(self, columns: Sequence[int]) -> np.ndarray:
        """Per seed: the mean mIoU over these sequences."""
        return self.miou[:, list(columns)].mean(axis=1)


def read_scores(csvs: Sequence[Path]) -> Scores:
    """mIoU per sequence of every seed's eval CSV (the seeds must cover the same sequences)."""
    per_seed = []
    for path in csvs:
        rows = read_eval_csv(path)
        if empty := [r["sequence"] for r in rows if not r["miou"]]:
            raise DataError(f"no mIoU for {', '.join(empty)}: not one of its frames has a labelled pixel", path=path,
                            fix="check that list's labels (g2a inspect), or give that height another eval list")
        per_seed.append({r["sequence"]: (row_height(r), float(r["miou"])) for r in rows})
    first = per_seed[0]
    for path, other in zip(csvs[1:], per_seed[1:], strict=True):
        if set(other) != set(first):
            raise DataError(f"evaluates {sorted(other)}, but {csvs[0]} (another seed of the same run) evaluates "
                            f"{sorted(first)}", path=path,
                            fix="rerun the eval of every seed on the same sequences (the same config)")
    sequences = tuple(sorted(first, key=lambda s: (math.isnan(first[s][0]), first[s][0], s)))
    miou = np.array([[seed[s][1] for s in sequences] for seed in per_seed])
    return Scores(sequences, tuple(first[s][0] for s in sequences), miou)


def read_runs(runs: Sequence[Runs]) -> dict[str, Scores]:
    """Each run's scores, by run name (each CSV read once)."""
    return {r.name: read_scores(r.csvs) for r in runs}


def sample_std(values: Sequence[float] | np.ndarray, axis: int | None = None) -> np.ndarray | float:
    """Sample standard deviation (ddof=1), NaN for fewer than two values: the paper's "std" (Table 3's
    Ground-only heights 0.672 ... 0.365 give its 0.105, Ours' its 0.047; the population std gives 0.099, 0.044)."""
    array = np.asarray(values, dtype=np.float64)
    count = array.size if axis is None else array.shape[axis]
    if count < 2:
        return np.full(np.delete(array.shape, axis), np.nan) if axis is not None else float("nan")
    std = array.std(axis=axis, ddof=1)
    return float(std) if axis is None else std


def reference_scores(scores: Mapping[str, Scores], reference: str) -> Scores:
    """The scores of the RAI's baseline `reference`, which must be one of the runs."""
    if reference not in scores:
        raise ConfigError(f"the RAI's reference {reference!r} is not among the runs ({', '.join(scores)})",
                          fix=f"pass --reference NAME with one of them, or add --run {reference}=CSV")
    return scores[reference]


def main_table(runs: Sequence[Runs], reference: str = "Ground-only") -> list[Row]:
    """Paper Tables 3/4: mIoU per flight height, mean and std over heights, RAI of the mean and at the top."""
    return main_table_of(read_runs(runs), reference)


def main_table_of(scores: Mapping[str, Scores], reference: str = "Ground-only") -> list[Row]:
    """The main table of scores already read (see `main_table`)."""
    ref = reference_scores(scores, reference)
    ref_flight = ref.height_means()
    table = []
    for name, s in scores.items():
        if [s.sequences[k] for k in s.flight] != [ref.sequences[k] for k in ref.flight]:
            raise DataError(f"{name} is evaluated on the flight sequences {[s.sequences[k] for k in s.flight]}, "
                            f"{reference} on {[ref.sequences[k] for k in ref.flight]}: their means and RAI would "
                            "compare other heights", fix="evaluate every run on the same heights (the same config)")
        per_height = s.height_means()
        row: Row = {"method": name, "seeds": s.miou.shape[0]}
        row.update({f"{s.sequences[k]} ({s.heights[k]:g} m)": float(v) for k, v in zip(s.flight, per_height,
                                                                                      strict=True)})
        means = s.mean_over(s.flight)
        row["mean"] = float(means.mean())
        row["mean_seed_std"] = float(sample_std(means))
        row["std_over_heights"] = float(sample_std(per_height))
        row["rai_mean"] = float(rai(per_height.mean(), ref_flight.mean()))
        row["rai_top"] = float(rai(per_height[-1], ref_flight[-1]))
        table.append(row)
    return table


def generalisation_table(runs: Sequence[Runs], reference: str = "Ground-only") -> list[Row]:
    """Paper Table 5: every method on the test sequence (another area, random heights), with RAI."""
    scores = read_runs(runs)
    ref = reference_scores(scores, reference)
    if not ref.test:
        raise DataError(f"no test sequence in {reference}'s eval CSV, which the generalisation table needs",
                        path=next(r.csvs[0] for r in runs if r.name == reference),
                        fix="give the data set one (datasets.<name>.test in the config) and rerun its eval")
    ref_test = ref.mean_over(ref.test).mean()
    table = []
    for name, s in scores.items():
        test = s.mean_over(s.test)
        table.append({"method": name, "seeds": len(test), "test_miou": float(test.mean()),
                      "test_seed_std": float(sample_std(test)), "rai": float(rai(test.mean(), ref_test))})
    return table


def gap_closed(table: Sequence[Row], method: str, reference: str = "Ground-only", oracle: str = "Oracle") -> float:
    """Share of the reference-to-Oracle gap in mean mIoU that `method` closes."""
    means = {str(r["method"]): float(r["mean"]) for r in table}  # type: ignore[arg-type]
    gap = means[oracle] - means[reference]
    return float((means[method] - means[reference]) / gap) if gap > 0 else float("nan")


def adaptability_table(curves: Mapping[str, Mapping[float, Path]]) -> list[Row]:
    """Paper Fig. 8: for each maximum height h_i, each method's mean mIoU over the flight heights 2..h_i.

    `curves[method][h_i]` is the eval CSV of that method's model trained up to h_i (Ground-only: the same
    N_1 for every h_i); each CSV is averaged over its fixed heights not above h_i.
    """
    max_heights = sorted({h for per in curves.values() for h in per})
    table = []
    for top in max_heights:
        row: Row = {"max_height": top}
        for method, per in curves.items():
            if top not in per:
                continue
            s = read_scores([per[top]])
            columns = [k for k in s.flight if s.heights[k] <= top]
            row[method] = float(s.mean_over(columns)[0])
        table.append(row)
    return table


def progression_table(stages: Mapping[int, Path]) -> list[Row]:
    """Paper Fig. 9: mIoU of N_i on every flight height (and the test sequence), a row per stage."""
    table = []
    for i in sorted(stages):
        s = read_scores([stages[i]])
        row: Row = {"model": f"N{i}"}
        row.update({s.sequences[k]: float(s.miou[0, k]) for k in range(len(s.sequences))})
        row["mean"] = float(s.mean_over(s.flight)[0])
        table.append(row)
    return table


def ablation_table(runs: Sequence[Runs], reference: str = "Ground-only") -> list[Row]:
    """Paper Fig. 10: mean mIoU over the flight heights and on the test sequence of each variant."""
    scores = read_runs(runs)
    ref = reference_scores(scores, reference)
    ref_mean = ref.mean_over(ref.flight).mean()
    table = []
    for name, s in scores.items():
        means = s.mean_over(s.flight)
        mean = means.mean()
        row: Row = {"variant": name, "seeds": s.miou.shape[0], "mean": float(mean),
                    "mean_seed_std": float(sample_std(means))}
        if s.test:
            row["test"] = float(s.mean_over(s.test).mean())
        row["rai_mean"] = float(rai(mean, ref_mean))  # of the unrounded means: the reference's is 0
        table.append(row)
    return table


def per_class_table(evals: Mapping[str, Path], summary: Mapping[str, Any]) -> list[Row]:
    """Paper Tables 8/9: IoU of each class with its pixel share, on the test sequence where the eval CSVs have
    one (Table 8: "on the AirSim-Drone test set"; its row is one confusion matrix over the split), else averaged
    over the flight heights (Table 9: AIRs-Street's UAV02 to UAV09). The shares are of the same split's labelled
    pixels, from `g2a inspect --json`'s `summary`."""
    means: dict[str, dict[str, float]] = {}
    split = ""
    for name, path in evals.items():
        rows = read_eval_csv(path)
        test = [r for r in rows if math.isnan(row_height(r))]  # as Scores.test and Scores.flight split them
        rows = test or [r for r in rows if not math.isnan(row_height(r))]
        sequences = sorted(r["sequence"] for r in rows)
        if split and sequences != split:
            raise DataError(f"covers {sequences}, but the first eval CSV {next(iter(evals.values()))} covers {split}",
                            path=path, fix="evaluate both models on the same sequences (the same config)")
        split = sequences
        classes = [key.removeprefix("iou_") for key in rows[0] if key.startswith("iou_")]
        means[name] = {c: float(np.nanmean([float(r[f"iou_{c}"] or "nan") for r in rows])) for c in classes}
    shares = split_shares(summary, split, tested=bool(test))
    names = list(means)
    table = []
    for c in means[names[0]]:
        row: Row = {"class": c, "share": float(shares.get(c, float("nan")))}
        row.update({n: float(means[n][c]) for n in names})
        if len(names) == 2:
            row["rai"] = float(rai(means[names[1]][c], means[names[0]][c]))
        table.append(row)
    return table


def split_shares(summary: Mapping[str, Any], sequences: Sequence[str], tested: bool) -> dict[str, float]:
    """Each class's share of the labelled pixels of `sequences` (the test list, or flight heights pooled by
    their pixel counts), from a `g2a inspect --json` summary."""
    if tested:
        entries = [summary.get("test") or {}]
    else:
        entries = [h for h in summary.get("heights") or [] if h.get("sequence") in set(sequences)]
    if not entries or not all("class_shares" in e for e in entries) or \
            (not tested and {e["sequence"] for e in entries} != set(sequences)):
        raise ConfigError(f"the data summary has no class shares of {', '.join(sequences)}",
                          fix="give the summary JSON that `g2a inspect --json` writes for this data set's config")
    pixels = np.array([float(e.get("labelled_pixels", 1)) for e in entries])
    weights = pixels / pixels.sum() if pixels.sum() > 0 else np.full(len(entries), 1 / len(entries))
    return {c: float(sum(w * e["class_shares"][c] for w, e in zip(weights, entries, strict=True)))
            for c in entries[0]["class_shares"]}
