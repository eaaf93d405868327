"""Decode and validate one image or label file: every defect becomes a DataError naming the file and the fix.

Images must be 8-bit RGB (RGBA is read as its colours, the alpha dropped); labels must be lossless (not JPEG)
single-channel maps of class ids ('L', 'P' whose indices are the ids, or 16/32-bit integer maps with values
below 256), of their image's size or that size scaled by one factor (to within a pixel).
Images are resized bilinearly, labels with nearest neighbour, to the training resolution (H, W).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from PIL import Image

from g2a.errors import DataError

LABEL_MODES = ("L", "P", "I;16", "I;16L", "I;16B", "I;16N", "I")
_DECODE_ERRORS = (OSError, SyntaxError, ValueError, EOFError, Image.DecompressionBombError)
_MAX_LISTED = 10


def _open(path: Path, data: bytes | None, what: str) -> Image.Image:
    """Open and fully decode a file (or its bytes, already read); unreadable files raise DataError."""
    path = Path(path)
    if data is None and not path.is_file():
        raise DataError(f"{what} file not found", path=path,
                        fix="restore the file or remove it from the list")
    try:
        with Image.open(io.BytesIO(data) if data is not None else path) as image:
            image.load()
            return image
    except _DECODE_ERRORS as error:
        raise DataError(
            f"cannot decode the {what} ({error})", path=path,
            fix="replace the file with an intact copy (it is corrupt, truncated or not an image)",
        ) from None


def _describe(mode: str) -> str:
    """A mode with a word on what it is, for messages."""
    words = (("L", "grayscale"), ("LA", "grayscale with alpha"), ("P", "palette"), ("RGBA", "with alpha"),
             ("1", "1-bit"), ("CMYK", "CMYK"), ("I;16", "16-bit"), ("I", "32-bit integer"), ("F", "float"))
    word = next((w for m, w in words if m == mode), "")
    return f"mode {mode!r}" + (f" ({word})" if word else "")


def _as_rgb(image: Image.Image, path: Path) -> Image.Image:
    """The image as RGB: RGB as is, RGBA with its alpha dropped (the colours as stored, as the public code's
    `convert('RGB')` reads them: some AirSim versions write camera frames with alpha 0); anything else raises
    DataError."""
    if image.mode == "RGB":
        return image
    if image.mode == "RGBA":
        return image.convert("RGB")
    raise DataError(f"expected an RGB image, got {_describe(image.mode)}", path=path,
                    fix="save the image as 8-bit RGB (is an image listed where a label belongs?)")


def image_size(path: str | Path, data: bytes | None = None) -> tuple[int, int]:
    """(H, W) of an image file (or its bytes, already read) from its header, without decoding the pixels."""
    path = Path(path)
    try:
        with Image.open(io.BytesIO(data) if data is not None else path) as image:
            width, height = image.size
    except _DECODE_ERRORS as error:
        raise DataError(f"cannot read the image header ({error})", path=path,
                        fix="replace the file with an intact copy") from None
    return height, width


def decode_image(path: str | Path, data: bytes | None = None) -> np.ndarray:
    """The image at its stored size as an (H, W, 3) uint8 array."""
    path = Path(path)
    return np.asarray(_as_rgb(_open(path, data, "image"), path), dtype=np.uint8).copy()


def decode_label(
    path: str | Path, num_classes: int, ignore_index: int, data: bytes | None = None,
    palette: Sequence[Sequence[int]] | None = None,
) -> np.ndarray:
    """The label map at its stored size as an (H, W) uint8 array of class ids or the ignore index.

    `palette` (the data set's class colours) lets a palette PNG be checked: its indices are read as the ids.
    """
    path = Path(path)
    image = _open(path, data, "label")
    if image.format == "JPEG":
        raise DataError("the label map is a JPEG: its lossy compression changes class ids near every edge",
                        path=path, fix="save label maps as PNG (lossless), from the original labels")
    if image.mode not in LABEL_MODES:
        hint = ""
        if image.mode in ("RGB", "RGBA"):
            hint = (" whose three channels are equal: class ids written three times? Save one channel (mode L)"
                    if _grey(np.asarray(image.convert("RGB"))) else
                    " (a colour-coded label? Its colours would have to become class ids: the config's palette "
                    "gives each class's colour)")
        raise DataError(
            f"expected a single-channel label map of class ids, got {_describe(image.mode)}{hint}", path=path,
            fix=f"save labels as 8-bit single-channel PNGs of class ids 0..{num_classes - 1} "
            f"(ignore {ignore_index})",
        )
    values = np.asarray(image)
    check_label_values(values, num_classes, ignore_index, path)
    if image.mode == "P" and palette:
        check_palette_order(image, values, palette, ignore_index, path)
    return values.astype(np.uint8, copy=False).copy()


def _grey(rgb: np.ndarray) -> bool:
    """Whether an (H, W, 3) array has the same value in its three channels at every pixel."""
    return bool((rgb[..., 0] == rgb[..., 1]).all() and (rgb[..., 1] == rgb[..., 2]).all())


def check_palette_order(image: Image.Image, values: np.ndarray, palette: Sequence[Sequence[int]],
                        ignore_index: int, path: Path) -> None:
    """Raise DataError for a palette PNG whose used colours are distinct class colours, two or more, but some
    under another class's index (a colour-coded label re-saved by a PNG optimiser, or the config's class
    order not the files'): read by index, its classes would swap. One colour alone may match by chance."""
    stored = image.getpalette() or []
    classes_of: dict[tuple[int, ...], set[int]] = {}
    for k, rgb in enumerate(palette):
        classes_of.setdefault(tuple(int(c) for c in rgb), set()).add(k)
    used = [int(i) for i in np.flatnonzero(np.bincount(values.ravel(), minlength=256)) if i != ignore_index]
    colours = {i: tuple(stored[3 * i:3 * i + 3]) for i in used}
    if len(used) < 2 or len(set(colours.values())) < len(used) or any(c not in classes_of for c in colours.values()):
        return  # indices with colours of their own: the ids are the indices
    moved = [(i, min(classes_of[colour])) for i, colour in colours.items() if i not in classes_of[colour]]
    if moved:
        shown = ", ".join(f"index {i} has class {k}'s colour" for i, k in moved[:_MAX_LISTED])
        raise DataError(
            f"a palette label map whose colours are the data set's class colours under other indices ({shown}): "
            "read by index, as label maps are, those classes would swap",
            path=path, fix="save it as a single-channel PNG of class ids, or with the palette in class order "
            "(index k = class k); if the files are right, reorder `classes` and `palette` in the config to match",
        )


def check_label_values(values: np.ndarray, num_classes: int, ignore_index: int, path: Path) -> None:
    """Raise DataError listing the values that are neither a class id nor the ignore index."""
    if values.dtype == np.uint8:
        present = np.flatnonzero(np.bincount(values.ravel(), minlength=256))
    else:
        present = np.unique(values)
    bad = [int(v) for v in present if not (0 <= v < num_classes or v == ignore_index)]
    if bad:
        shown = ", ".join(str(v) for v in bad[:_MAX_LISTED]) + (", ..." if len(bad) > _MAX_LISTED else "")
        raise DataError(
            f"label values {shown} are neither class ids 0..{num_classes - 1} nor the ignore index "
            f"{ignore_index}",
            path=path,
            fix="relabel those pixels, or correct `classes`/`ignore_index` of the data set in the config",
        )


def resize_image(image: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """Bilinear resize of an (H, W, 3) uint8 image to (H', W')."""
    height, width = size_hw
    if image.shape[:2] == (height, width):
        return image
    resized = Image.fromarray(image).resize((width, height), Image.Resampling.BILINEAR)
    return np.asarray(resized, dtype=np.uint8).copy()


def resize_label(label: np.ndarray, size_hw: tuple[int, int]) -> np.ndarray:
    """Nearest-neighbour resize of an (H, W) uint8 label map to (H', W')."""
    height, width = size_hw
    if label.shape == (height, width):
        return label
    resized = Image.fromarray(label).resize((width, height), Image.Resampling.NEAREST)
    return np.asarray(resized, dtype=np.uint8).copy()


def same_proportions(a_hw: tuple[int, int], b_hw: tuple[int, int], tolerance: float = 0.01) -> bool:
    """Whether two (H, W) sizes have the same aspect ratio, to `tolerance` of the first's."""
    ratio = a_hw[1] / a_hw[0]
    return abs(b_hw[1] / b_hw[0] - ratio) <= tolerance * ratio


def scaled_copy(image_hw: tuple[int, int], label_hw: tuple[int, int]) -> bool:
    """Whether a label map's size is its image's scaled by one factor, to within one label pixel (a cropped or
    padded label is not: its pixels would be stretched off their image's)."""
    (ih, iw), (lh, lw) = image_hw, label_hw
    return abs(lh / ih - lw / iw) * max(lh, lw) <= 1.0


def check_label_size(
    image_hw: tuple[int, int], label_hw: tuple[int, int], image: Path | None, label: Path
) -> None:
    """Raise DataError if a label map cannot be paired with its image pixel for pixel.

    A label stored at its image's size scaled by one factor (a 384x216 label map of a 768x432 image) is resized
    to the training resolution with nearest-neighbour, as the image is bilinearly.
    """
    if not scaled_copy(image_hw, label_hw):
        which = f"its image {image}" if image is not None else "its image"
        raise DataError(
            f"label is {label_hw[1]}x{label_hw[0]} px but {which} is {image_hw[1]}x{image_hw[0]} px: not one "
            "scaled by a single factor, so no resize pairs their pixels",
            path=label,
            fix="pair each image with its own label map (its size, or its size scaled, uncropped)",
        )


def load_image(path: str | Path, size_hw: tuple[int, int], *, data: bytes | None = None) -> np.ndarray:
    """Decode, validate and bilinearly resize an RGB image to an (H, W, 3) uint8 array."""
    return resize_image(decode_image(path, data), size_hw)


def load_label(
    path: str | Path, size_hw: tuple[int, int], num_classes: int, ignore_index: int, *,
    image_hw: tuple[int, int] | None = None, data: bytes | None = None, palette: Sequence[Sequence[int]] | None = None,
) -> np.ndarray:
    """Decode, validate and nearest-resize a label map to (H, W) uint8; `image_hw` checks its image's size."""
    label = decode_label(path, num_classes, ignore_index, data, palette)
    if image_hw is not None:
        check_label_size(image_hw, label.shape[:2], None, Path(path))
    return resize_label(label, size_hw)


class LoadedFrame(NamedTuple):
    """One frame at the training resolution, with the sizes (H, W) its files are stored at."""

    image: np.ndarray
    label: np.ndarray | None
    stored_hw: tuple[int, int]
    label_stored_hw: tuple[int, int] | None


def load_pair(
    image_path: Path, label_path: Path | None, size_hw: tuple[int, int], num_classes: int, ignore_index: int,
    *, image_data: bytes | None = None, label_data: bytes | None = None, palette: Sequence[Sequence[int]] | None = None,
) -> LoadedFrame:
    """Decode, validate (the label's size fits its image's) and resize one frame."""
    image = decode_image(image_path, image_data)
    stored_hw = (image.shape[0], image.shape[1])
    if label_path is None:
        return LoadedFrame(resize_image(image, size_hw), None, stored_hw, None)
    label = decode_label(label_path, num_classes, ignore_index, label_data, palette)
    label_hw = (label.shape[0], label.shape[1])
    check_label_size(stored_hw, label_hw, Path(image_path), Path(label_path))
    return LoadedFrame(resize_image(image, size_hw), resize_label(label, size_hw), stored_hw, label_hw)
