"""The paper's figures as PNG: mIoU against height (with the seeds' spread), adaptability to the maximum
height (Fig. 8), progression of N_i (Fig. 9), and the qualitative comparison of predictions (Fig. 6/7)."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from g2a.data.palette import colorize
from g2a.data.store import read_frame_store
from g2a.errors import DataError
from g2a.io import atomic_path
from g2a.paper import Row, Runs, read_scores, sample_std

if TYPE_CHECKING:  # torch only where a figure runs a model: the plots' jobs start without it
    import torch


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(figure: Any, out: Path, provenance: Mapping[str, str] | None = None) -> Path:
    """Write the figure as PNG (atomically), with the provenance as its text chunk where one is given."""
    from g2a.provenance import png_text

    metadata = png_text(provenance)
    figure.tight_layout()
    with atomic_path(out) as tmp:
        figure.savefig(tmp, format="png", metadata=metadata)
    _pyplot().close(figure)
    return out


def plot_runs_vs_height(runs: Sequence[Runs], out: Path, title: str = "",
                        provenance: Mapping[str, str] | None = None) -> Path:
    """One line per method: mean mIoU over seeds at each flight height, shaded by the seeds' (sample) std."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(6.5, 4.2), dpi=120)
    for run in runs:
        s = read_scores(run.csvs)
        heights = np.array([s.heights[k] for k in s.flight])
        values = s.miou[:, s.flight]
        mean, std = values.mean(axis=0), sample_std(values, axis=0)
        (line,) = axis.plot(heights, mean, marker="o", label=run.name + (f" ({len(run.csvs)} seeds)"
                                                                         if len(run.csvs) > 1 else ""))
        if len(run.csvs) > 1:
            axis.fill_between(heights, mean - std, mean + std, color=line.get_color(), alpha=0.2)
    axis.set(xlabel="flight height (m)", ylabel="mIoU", title=title)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return _save(figure, out, provenance)


def plot_adaptability(table: Sequence[Row], out: Path, provenance: Mapping[str, str] | None = None) -> Path:
    """Paper Fig. 8: mean mIoU over heights 2..h_i against the maximum height h_i, a line per method."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(6.5, 4.2), dpi=120)
    methods = [k for k in table[0] if k != "max_height"]
    for method in methods:
        points = [(float(r["max_height"]), float(r[method])) for r in table if method in r]  # type: ignore[arg-type]
        axis.plot([p[0] for p in points], [p[1] for p in points], marker="o", label=method)
    axis.set(xlabel="maximum flight height h_i (m)", ylabel="mean mIoU over 2..h_i")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    return _save(figure, out, provenance)


def plot_progression(table: Sequence[Row], heights: Mapping[str, float], out: Path,
                     provenance: Mapping[str, str] | None = None) -> Path:
    """Paper Fig. 9: mIoU of each N_i on every flight height; later stages drawn darker."""
    plt = _pyplot()
    figure, axis = plt.subplots(figsize=(6.5, 4.2), dpi=120)
    sequences = sorted((s for s in heights if not math.isnan(heights[s])), key=lambda s: heights[s])
    colours = plt.get_cmap("viridis")(np.linspace(0.9, 0.0, len(table)))
    for row, colour in zip(table, colours, strict=True):
        axis.plot([heights[s] for s in sequences], [float(row[s]) for s in sequences], marker=".",  # type: ignore[arg-type]
                  color=colour, label=str(row["model"]))
    axis.set(xlabel="flight height (m)", ylabel="mIoU")
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7, ncol=2)
    return _save(figure, out, provenance)


def pick_frames(count: int, frames: int) -> list[int]:
    """`count` frame indices spread evenly over a store of `frames` frames."""
    if frames < 1:
        return []
    return sorted({int(round(v)) for v in np.linspace(0, frames - 1, min(count, frames) + 2)[1:-1]}) or [0]


def qualitative_figure(models: Mapping[str, Path], stores: Sequence[tuple[str, Path]], palette: Sequence[Sequence[int]],
                       ignore_index: int, out: Path, frames_per_store: int = 1,
                       device: torch.device | None = None, provenance: Mapping[str, str] | None = None,
                       classes: Sequence[str] | None = None) -> Path:
    """Paper Fig. 6/7: a row per frame (image, ground truth, each model's prediction), in the palette's colours
    (`classes`: the data set's class names, which every model must have been trained with)."""
    import torch

    from g2a.inference import model_from_checkpoint, predict_batches
    from g2a.models import check_compatible

    device = device or torch.device("cpu")
    rows: list[tuple[str, np.ndarray, np.ndarray]] = []
    attrs = []
    for label, path in stores:
        store = read_frame_store(path)
        attrs.append(store.attrs)
        if store.labels is None:
            raise DataError("frame store has no labels, and the qualitative figure shows the ground truth",
                            path=path, fix="draw it from labelled evaluation frames")
        for k in pick_frames(frames_per_store, len(store)):
            rows.append((label, store.images[k], store.labels[k]))
    images = np.stack([r[1] for r in rows])
    loaded = {}
    for name, checkpoint in models.items():  # every model checked before the first predicts
        model, recorded = model_from_checkpoint(checkpoint, device)
        for store_attrs in attrs:  # a model of another data set would colour its classes with this palette
            check_compatible(recorded, num_classes=int(store_attrs["num_classes"]),
                             dataset=str(store_attrs["dataset"]), classes=classes, path=checkpoint)
        loaded[name] = model
    predictions = {name: np.concatenate([labels for labels, _ in predict_batches(model, images, 16, device)])
                   for name, model in loaded.items()}
    columns = ["image", "ground truth", *models]
    plt = _pyplot()
    h, w = images.shape[1:3]
    figure, axes = plt.subplots(len(rows), len(columns), squeeze=False, dpi=120,
                                figsize=(1.9 * len(columns), 1.9 * h / w * len(rows) + 0.4))
    for r, (label, image, truth) in enumerate(rows):
        panels = [image, colorize(truth, palette, ignore_index)]
        panels += [colorize(predictions[name][r], palette, ignore_index) for name in models]
        for c, panel in enumerate(panels):
            axis = axes[r][c]
            axis.imshow(panel, interpolation="nearest")
            axis.set_xticks([])
            axis.set_yticks([])
            if r == 0:
                axis.set_title(columns[c], fontsize=8)
            if c == 0:
                axis.set_ylabel(label, fontsize=8)
    return _save(figure, out, provenance)
