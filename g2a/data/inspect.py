"""`g2a inspect`: frame counts, class pixel shares per height and a montage PNG, read from the raw data.

Class shares of a height come from its labelled lists (the ground's labelled train list; a flight height's
evaluation list), counted at the training resolution; shares are fractions of the non-ignored pixels and
sum to 1. `overall` pools every labelled list read (all heights and the test sequence).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from g2a.data.images import image_size, load_image, load_label
from g2a.data.layouts import FrameRef, check_root, listed_csv, read_frame_list
from g2a.data.palette import IGNORE_COLOUR, colorize
from g2a.data.shares import pixel_shares
from g2a.data.spec import DatasetSpec, FrameList, HeightSpec
from g2a.io import atomic_path, sha256_file

PAD = 4
SWATCH = 12
BACKGROUND = (255, 255, 255)
TEXT_COLOUR = (0, 0, 0)
_FALLBACK_CHAR_W = 6


# --- counting -------------------------------------------------------------------------------------------
class _Lists:
    """Per-call cache of parsed lists and their class pixel counts (read each list once)."""

    def __init__(self, spec: DatasetSpec) -> None:
        self.spec = spec
        self._refs: dict[str, list[FrameRef]] = {}
        self._counts: dict[str, np.ndarray] = {}

    def refs(self, fl: FrameList) -> list[FrameRef]:
        if fl.name not in self._refs:
            self._refs[fl.name] = read_frame_list(self.spec, fl)
        return self._refs[fl.name]

    def counts(self, fl: FrameList) -> np.ndarray:
        """(256,) pixel counts per label value over the list's labels at the training resolution."""
        if fl.name not in self._counts:
            total = np.zeros(256, dtype=np.int64)
            for ref in self.refs(fl):
                label = self._label(ref)
                total += np.bincount(label.ravel(), minlength=256)
            self._counts[fl.name] = total
        return self._counts[fl.name]

    def _label(self, ref: FrameRef) -> np.ndarray:
        spec = self.spec
        assert ref.label is not None
        return load_label(ref.label, spec.resolution, spec.num_classes, spec.ignore_index,
                          image_hw=image_size(ref.image), palette=spec.palette)


def _shares(spec: DatasetSpec, counts: np.ndarray) -> dict[str, Any]:
    """Class shares (of non-ignored pixels), the ignored share (of all pixels) and the pixel counts."""
    shares, ignored_share = pixel_shares(counts, spec.num_classes)
    return {
        "class_shares": {name: float(shares[k]) for k, name in enumerate(spec.classes)},
        "ignored_share": ignored_share,
        "labelled_pixels": int(counts[: spec.num_classes].sum()),
        "ignored_pixels": int(counts[spec.num_classes:].sum()),
    }


def _share_lists(height: HeightSpec, is_ground: bool) -> list[FrameList]:
    """The labelled lists a height's class shares are counted on (one per distinct store name)."""
    if is_ground:
        candidates = [height.train, height.eval]
    else:
        candidates = [height.eval] if height.eval is not None else [height.train]
    chosen: list[FrameList] = []
    for fl in candidates:
        if fl is not None and fl.labelled and fl.name not in {c.name for c in chosen}:
            chosen.append(fl)
    return chosen


def _list_entry(lists: _Lists, fl: FrameList | None) -> dict[str, Any] | None:
    if fl is None:
        return None
    return {"list": fl.name, "csv": listed_csv(lists.spec, fl), "frames": len(lists.refs(fl)), "labelled": fl.labelled}


# --- report ---------------------------------------------------------------------------------------------
def inspect_dataset(spec: DatasetSpec, montage_path: Path) -> dict[str, Any]:
    """Summarise the raw data set (counts, class shares per height, test, overall) and write the montage."""
    check_root(spec)
    lists = _Lists(spec)
    report: dict[str, Any] = {
        "dataset": spec.name, "layout": spec.layout, "root": str(spec.root),
        "resolution": list(spec.resolution), "classes": list(spec.classes), "ignore_index": spec.ignore_index,
        "lists": {}, "heights": [], "test": None,
    }
    for fl in spec.frame_lists():
        report["lists"][fl.name] = _list_entry(lists, fl)
    pooled = np.zeros(256, dtype=np.int64)
    used: set[str] = set()
    rows: list[tuple[str, FrameRef | None]] = []
    for k, height in enumerate(spec.heights):
        share_lists = _share_lists(height, is_ground=(k == 0))
        counts = _pool(lists, share_lists, pooled, used)
        entry = {"height": height.height, "sequence": height.sequence,
                 "train": _list_entry(lists, height.train), "eval": _list_entry(lists, height.eval),
                 "share_lists": [fl.name for fl in share_lists]}
        entry.update(_shares(spec, counts))
        report["heights"].append(entry)
        sample_list = share_lists[0] if share_lists else height.train
        rows.append((f"{height.height:g} m\n{height.sequence}", _middle(lists.refs(sample_list))))
    if spec.test is not None:
        counts = _pool(lists, [spec.test] if spec.test.labelled else [], pooled, used)
        report["test"] = {**_list_entry(lists, spec.test), **_shares(spec, counts)}
        rows.append((f"test\n{spec.test.name}", _middle(lists.refs(spec.test))))
    report["overall"] = {"share_lists": sorted(used), **_shares(spec, pooled)}
    report["provenance"] = inspect_provenance(spec)
    report["montage"] = str(write_montage(spec, rows, Path(montage_path), report["provenance"]))
    return report


def inspect_provenance(spec: DatasetSpec) -> dict[str, str]:
    """What the summary and the montage record: the data set's entry they describe and its frame lists' CSVs
    (the images are the lists' rows; `prepare`'s stores record every frame's bytes)."""
    from g2a.data.layouts import csv_path
    from g2a.provenance import provenance_attrs

    config = {"dataset": spec.name, "layout": spec.layout, "root": str(spec.root), "classes": list(spec.classes),
              "ignore_index": spec.ignore_index, "palette": [list(rgb) for rgb in spec.palette],
              "resolution": list(spec.resolution)}
    csvs = [csv_path(spec, fl) for fl in spec.frame_lists()]
    return provenance_attrs(kind="inspect", config=config,
                            inputs={str(path): sha256_file(path) for path in csvs if path.is_file()})


def _pool(lists: _Lists, share_lists: list[FrameList], pooled: np.ndarray, used: set[str]) -> np.ndarray:
    """Counts over `share_lists`; each list is added to `pooled` the first time it is seen."""
    counts = np.zeros(256, dtype=np.int64)
    for fl in share_lists:
        counts += lists.counts(fl)
        if fl.name not in used:
            used.add(fl.name)
            pooled += lists.counts(fl)
    return counts


def _middle(refs: list[FrameRef]) -> FrameRef:
    return refs[len(refs) // 2]


# --- montage --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class MontageLayout:
    """Pixel geometry of the montage: a text column, image and label tiles per row, then the legend."""

    tile_h: int
    tile_w: int
    text_w: int
    rows: int
    legend_cols: int
    legend_rows: int
    legend_entry_w: int
    legend_row_h: int

    @property
    def width(self) -> int:
        return PAD + self.text_w + PAD + self.tile_w + PAD + self.tile_w + PAD

    @property
    def legend_top(self) -> int:
        return PAD + self.rows * (self.tile_h + PAD)

    @property
    def height(self) -> int:
        return self.legend_top + self.legend_rows * self.legend_row_h + PAD

    def row_top(self, row: int) -> int:
        return PAD + row * (self.tile_h + PAD)

    @property
    def image_left(self) -> int:
        return PAD + self.text_w + PAD

    @property
    def label_left(self) -> int:
        return self.image_left + self.tile_w + PAD


def default_font() -> ImageFont.ImageFont | ImageFont.FreeTypeFont | None:
    """PIL's default font, or None where it cannot be loaded (text is then left out)."""
    try:
        return ImageFont.load_default()
    except (OSError, ValueError, ImportError, AttributeError):
        return None


def _text_w(font: Any, text: str) -> int:
    """Width of (multi-line) text in pixels."""
    lines = text.split("\n")
    if font is None:
        return _FALLBACK_CHAR_W * max(len(line) for line in lines)
    return max(math.ceil(font.getlength(line)) for line in lines)


def montage_layout(spec: DatasetSpec, row_texts: list[str], font: Any = None) -> MontageLayout:
    """The montage geometry for these rows' texts (font None measures with a fixed character width)."""
    tile_h, tile_w = spec.resolution
    text_w = max([_text_w(font, text) for text in row_texts] + [SWATCH])
    names = list(spec.classes) + ["ignore"]
    entry_w = SWATCH + PAD + max(_text_w(font, name) for name in names) + 2 * PAD
    width = PAD + text_w + PAD + 2 * tile_w + 2 * PAD
    cols = max(1, (width - PAD) // entry_w)
    return MontageLayout(tile_h=tile_h, tile_w=tile_w, text_w=text_w, rows=len(row_texts),
                         legend_cols=cols, legend_rows=math.ceil(len(names) / cols),
                         legend_entry_w=entry_w, legend_row_h=SWATCH + PAD)


def write_montage(spec: DatasetSpec, rows: list[tuple[str, FrameRef | None]], path: Path,
                  provenance: dict[str, str] | None = None) -> Path:
    """Draw one row per (text, frame): text, image, coloured label; then a class-colour legend; write PNG (with
    `provenance` in its text chunk, as the figures have theirs)."""
    font = default_font()
    layout = montage_layout(spec, [text for text, _ in rows], font)
    canvas = Image.new("RGB", (layout.width, layout.height), BACKGROUND)
    draw = ImageDraw.Draw(canvas)
    for row, (text, ref) in enumerate(rows):
        top = layout.row_top(row)
        if font is not None:
            draw.multiline_text((PAD, top), text, fill=TEXT_COLOUR, font=font)
        if ref is None:
            continue
        canvas.paste(Image.fromarray(load_image(ref.image, spec.resolution)), (layout.image_left, top))
        if ref.label is not None:
            label = load_label(ref.label, spec.resolution, spec.num_classes, spec.ignore_index, palette=spec.palette)
            coloured = colorize(label, spec.palette, spec.ignore_index)
            canvas.paste(Image.fromarray(coloured), (layout.label_left, top))
    _draw_legend(draw, spec, layout, font)
    from PIL.PngImagePlugin import PngInfo

    from g2a.provenance import png_text

    info = PngInfo()
    for key, text in png_text(provenance).items():
        info.add_text(key, text)
    with atomic_path(path) as tmp:
        canvas.save(tmp, format="PNG", pnginfo=info)
    return path


def _draw_legend(draw: ImageDraw.ImageDraw, spec: DatasetSpec, layout: MontageLayout, font: Any) -> None:
    entries = [(name, tuple(rgb)) for name, rgb in zip(spec.classes, spec.palette, strict=True)]
    entries.append(("ignore", IGNORE_COLOUR))
    for k, (name, rgb) in enumerate(entries):
        left = PAD + (k % layout.legend_cols) * layout.legend_entry_w
        top = layout.legend_top + (k // layout.legend_cols) * layout.legend_row_h
        draw.rectangle([left, top, left + SWATCH - 1, top + SWATCH - 1], fill=rgb, outline=TEXT_COLOUR)
        if font is not None:
            draw.text((left + SWATCH + PAD, top), name, fill=TEXT_COLOUR, font=font)


# --- text -----------------------------------------------------------------------------------------------
def format_report(report: dict[str, Any]) -> str:
    """The inspection report as readable text: frames per sequence, then class shares (%) per height."""
    lines = [
        f"data set {report['dataset']} (layout {report['layout']}, root {report['root']}, resolution "
        f"{report['resolution'][0]}x{report['resolution'][1]}, {len(report['classes'])} classes, "
        f"ignore {report['ignore_index']})",
        "",
        "frames per sequence",
    ]
    table = [["height", "sequence", "train list", "frames", "eval list", "frames"]]
    for entry in report["heights"]:
        table.append([f"{entry['height']:g} m", entry["sequence"], *_list_cells(entry["train"]),
                      *_list_cells(entry["eval"])])
    if report.get("test"):
        table.append(["test", "", *_list_cells(report["test"]), "", ""])
    lines += _align(table)
    lines += ["", "class shares, % of labelled pixels (ignored: % of all pixels)"]
    shares = [["", *report["classes"], "ignored"]]
    for entry in report["heights"]:
        shares.append([f"{entry['height']:g} m", *_share_cells(report, entry)])
    if report.get("test"):
        shares.append(["test", *_share_cells(report, report["test"])])
    shares.append(["all", *_share_cells(report, report["overall"])])
    lines += _align(shares, right_from=1)
    if report.get("montage"):
        lines += ["", f"montage: {report['montage']}"]
    return "\n".join(lines)


def _list_cells(entry: dict[str, Any] | None) -> list[str]:
    if entry is None:
        return ["-", "-"]
    return [entry["list"] + ("" if entry["labelled"] else " (unlabelled)"), str(entry["frames"])]


def _share_cells(report: dict[str, Any], entry: dict[str, Any]) -> list[str]:
    if not entry.get("labelled_pixels") and not entry.get("ignored_pixels"):
        return ["-"] * (len(report["classes"]) + 1)
    cells = [f"{100 * entry['class_shares'][name]:.1f}" for name in report["classes"]]
    return [*cells, f"{100 * entry['ignored_share']:.1f}"]


def _align(table: list[list[str]], right_from: int | None = None) -> list[str]:
    """Rows of cells as space-aligned text; columns from `right_from` on are right-aligned."""
    widths = [max(len(row[c]) for row in table) for c in range(len(table[0]))]
    out = []
    for row in table:
        cells = [
            cell.rjust(widths[c]) if right_from is not None and c >= right_from else cell.ljust(widths[c])
            for c, cell in enumerate(row)
        ]
        out.append("  ".join(cells).rstrip())
    return out
