"""How right a checkpoint's labels of a frame store are under each labelling view (pseudolabel.scales/hflip).

For each CHECKPOINT=STORE pair and each view, labels the store's frames as `g2a pseudolabel` would with
those views and prints their mIoU (and the IoU of each class) against the store's true labels, as a
Markdown table. It asks which test-time augmentation helps a teacher of the chain label the next height,
without training a chain per view.

A view is `S[,S...][+flip]`: the softmax averaged over the frame rescaled by each factor S (and mirrored).

Example (the ground teacher and a stage of a chain, labelling 3 m):
  python benchmarks/labelling_views.py results/synth/ours/N1.pt=results/synth/frames/uav03.h5 \\
      results/synth/variants/tta_labels/N2.pt=results/synth/frames/uav03.h5 \\
      --views 1 1+flip 1.25 1.5 1,1.25,1.5+flip --frames 100 --markdown docs/default/labelling_views.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from g2a.data.store import read_frame_store
from g2a.inference import model_from_checkpoint, predict_batches
from g2a.metrics import confusion_matrix, iou_per_class, mean_iou


def parse_view(text: str) -> tuple[tuple[float, ...], bool]:
    """'1,1.25+flip' -> ((1.0, 1.25), True)."""
    scales, _, flip = text.partition("+")
    if flip not in ("", "flip"):
        raise ValueError(f"view {text!r}: write S[,S...][+flip], e.g. 1,1.25+flip")
    return tuple(float(s) for s in scales.split(",")), flip == "flip"


def view_scores(checkpoint: Path, store: Path, views: list[str], frames: int | None,
                batch_size: int = 25) -> tuple[list[str], list[tuple[str, float, np.ndarray]]]:
    """The class names, and (view, mIoU, IoU per class) of the checkpoint's labels of the store's first
    `frames` frames."""
    device = torch.device("cpu")
    data = read_frame_store(store)
    if data.labels is None:
        raise SystemExit(f"{store} holds no true labels: give a store of a labelled sequence")
    images, truth = data.images[:frames], data.labels[:frames]
    num_classes, ignore = int(data.attrs["num_classes"]), int(data.attrs["ignore_index"])
    model, provenance = model_from_checkpoint(checkpoint, device)
    rows = []
    for view in views:
        scales, hflip = parse_view(view)
        labels = np.concatenate([batch for batch, _ in predict_batches(model, images, batch_size, device,
                                                                        scales=scales, hflip=hflip)])
        cm = confusion_matrix(labels, truth, num_classes, ignore)
        rows.append((view, mean_iou(cm), iou_per_class(cm)))
    return [str(name) for name in provenance["classes"]], rows


def markdown(table: list[tuple[str, str, str, float, np.ndarray]], classes: list[str]) -> str:
    """The rows (checkpoint, store, view, mIoU, IoU per class) as a Markdown table."""
    lines = ["| checkpoint | frames | view | mIoU | " + " | ".join(classes) + " |",
             "|---" * (4 + len(classes)) + "|"]
    for checkpoint, store, view, miou, ious in table:
        cells = [f"`{checkpoint}`", f"`{store}`", f"`{view}`", f"{miou:.3f}", *(f"{v:.2f}" for v in ious)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("pairs", nargs="+", metavar="CHECKPOINT=STORE")
    parser.add_argument("--views", nargs="+", default=["1", "1+flip"], help="default: %(default)s")
    parser.add_argument("--frames", type=int, help="the first N frames of each store (default: all)")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--markdown", type=Path, help="also write the table here")
    args = parser.parse_args(argv)
    for view in args.views:
        parse_view(view)  # refuse a malformed view before any work
    torch.set_num_threads(args.threads)
    table, classes = [], []
    for pair in args.pairs:
        checkpoint, _, store = pair.partition("=")
        if not store:
            parser.error(f"{pair!r}: give CHECKPOINT=STORE")
        classes, rows = view_scores(Path(checkpoint), Path(store), args.views, args.frames)
        for view, miou, ious in rows:
            table.append((checkpoint, store, view, miou, ious))
    text = markdown(table, classes)
    print(text, end="")
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text(text)


if __name__ == "__main__":
    main()
