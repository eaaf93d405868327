"""Decoding and validating single images and label maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fixtures import write_png
from PIL import Image

from g2a.data.images import decode_label, image_size, load_image, load_label, load_pair
from g2a.errors import DataError

RNG = np.random.default_rng(1)


def _rgb(size: tuple[int, int] = (24, 40)) -> np.ndarray:
    return RNG.integers(0, 256, size=(*size, 3), dtype=np.uint8)


def _message(call, *args, **kwargs) -> str:
    with pytest.raises(DataError) as info:
        call(*args, **kwargs)
    text = str(info.value)
    assert "\n" not in text and "Fix:" in text
    return text


def test_rgb_image_is_resized_bilinearly(tmp_path: Path) -> None:
    array = _rgb()
    path = write_png(tmp_path / "a.png", array)
    assert np.array_equal(load_image(path, (24, 40)), array)
    small = load_image(path, (12, 20))
    assert small.shape == (12, 20, 3) and small.dtype == np.uint8
    expected = np.asarray(Image.fromarray(array).resize((20, 12), Image.Resampling.BILINEAR))
    assert np.array_equal(small, expected)
    assert image_size(path) == (24, 40)


def test_rgba_is_read_as_its_colours_whatever_its_alpha(tmp_path: Path) -> None:
    """As the public code reads it (AirSim writes some camera frames with alpha 0): the alpha is dropped."""
    rgba = np.concatenate([_rgb(), np.full((24, 40, 1), 255, np.uint8)], axis=2)
    path = write_png(tmp_path / "opaque.png", rgba)
    assert np.array_equal(load_image(path, (24, 40)), rgba[..., :3])
    rgba[..., 3] = 0
    path = write_png(tmp_path / "transparent.png", rgba)
    assert np.array_equal(load_image(path, (24, 40)), rgba[..., :3])


@pytest.mark.parametrize("mode", ["L", "P"])
def test_non_rgb_image_is_rejected(tmp_path: Path, mode: str) -> None:
    path = tmp_path / f"{mode}.png"
    Image.fromarray(_rgb()).convert(mode).save(path)
    text = _message(load_image, path, (24, 40))
    assert text.startswith(f"{path}: expected an RGB image, got mode '{mode}'")


def test_truncated_image(tmp_path: Path) -> None:
    path = write_png(tmp_path / "cut.png", _rgb())
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    text = _message(load_image, path, (24, 40))
    assert str(path) in text and "cannot decode the image" in text and "truncated" in text


def test_garbage_and_missing_files(tmp_path: Path) -> None:
    path = tmp_path / "junk.png"
    path.write_bytes(b"this is not an image")
    assert "cannot decode the image" in _message(load_image, path, (24, 40))
    assert "not found" in _message(load_image, tmp_path / "nope.png", (24, 40))


def test_label_modes(tmp_path: Path) -> None:
    label = RNG.integers(0, 9, size=(24, 40), dtype=np.uint8)
    grey = write_png(tmp_path / "l.png", label)
    assert np.array_equal(load_label(grey, (24, 40), 9, 9), label)
    palette = tmp_path / "p.png"
    indexed = Image.new("P", (40, 24))
    indexed.putpalette([v for k in range(256) for v in (k, 255 - k, 7 * k % 256)])
    indexed.putdata(label.ravel().tolist())  # indices are the class ids
    indexed.save(palette)
    assert np.array_equal(load_label(palette, (24, 40), 9, 9), label)
    wide = write_png(tmp_path / "i16.png", label.astype(np.uint16))
    assert Image.open(wide).mode.startswith("I;16")
    decoded = load_label(wide, (24, 40), 9, 9)
    assert decoded.dtype == np.uint8 and np.array_equal(decoded, label)


CLASS_COLOURS = [(0, 255, 0), (128, 128, 128), (255, 228, 196), (0, 0, 255), (255, 255, 0)]


def _palette_png(path: Path, ids: np.ndarray, colours: list[tuple[int, int, int]]) -> Path:
    image = Image.new("P", (ids.shape[1], ids.shape[0]))
    image.putpalette([v for rgb in colours for v in rgb])
    image.putdata(ids.ravel().tolist())
    image.save(path)
    return path


def test_a_palette_label_in_class_order_or_with_colours_of_its_own_is_read_by_index(tmp_path: Path) -> None:
    label = RNG.integers(0, 5, size=(8, 12), dtype=np.uint8)
    in_order = _palette_png(tmp_path / "ordered.png", label, CLASS_COLOURS)
    assert np.array_equal(load_label(in_order, (8, 12), 5, 255, palette=CLASS_COLOURS), label)
    own = _palette_png(tmp_path / "own.png", label, [(k, k, k) for k in range(5)])
    assert np.array_equal(load_label(own, (8, 12), 5, 255, palette=CLASS_COLOURS), label)
    # one index alone whose colour (black) happens to be another class's: a chance match, read by index
    black_last = [*CLASS_COLOURS[:4], (0, 0, 0)]
    only_zero = _palette_png(tmp_path / "zero.png", np.zeros((8, 12), np.uint8), [(k, k, k) for k in range(5)])
    assert not load_label(only_zero, (8, 12), 5, 255, palette=black_last).any()
    # two classes of one colour (the config allows it), saved in class order
    shared = [(0, 0, 0), (10, 10, 10), (0, 0, 0), *CLASS_COLOURS[3:]]
    both = _palette_png(tmp_path / "shared.png", label, shared)
    assert np.array_equal(load_label(both, (8, 12), 5, 255, palette=shared), label)


@pytest.mark.parametrize("name", ["airsim", "airs"])
def test_the_shipped_data_sets_palettes_read_their_own_palette_labels(tmp_path: Path, name: str) -> None:
    """config.yaml's real data sets: a palette PNG in their class order (ids, colours, ignore value) reads as
    its ids, and the same classes under swapped colours are refused, with config.yaml's palette itself."""
    import yaml

    from g2a.config import dataset_spec

    config = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    spec = dataset_spec(config, name)
    colours = [tuple(rgb) for rgb in spec.palette]
    label = RNG.integers(0, spec.num_classes, size=(8, 12), dtype=np.uint8)
    label[0, :4] = np.arange(4)  # the first classes appear, whatever the draw
    label[-1, -1] = spec.ignore_index
    table = colours + [(0, 0, 0)] * (256 - len(colours))
    ordered = _palette_png(tmp_path / "ordered.png", label, table)
    assert np.array_equal(load_label(ordered, (8, 12), spec.num_classes, spec.ignore_index, palette=spec.palette),
                          label)
    swapped = table.copy()
    swapped[0], swapped[1] = table[1], table[0]
    relabelled = label.copy()
    relabelled[label == 0], relabelled[label == 1] = 1, 0
    text = _message(load_label, _palette_png(tmp_path / "swapped.png", relabelled, swapped), (8, 12),
                    spec.num_classes, spec.ignore_index, palette=spec.palette)
    assert "class colours under other indices" in text


def test_a_palette_label_with_the_class_colours_reordered_is_refused(tmp_path: Path) -> None:
    """pngquant and friends store a colour-coded label as a palette PNG in an order of their own."""
    label = RNG.integers(0, 5, size=(8, 12), dtype=np.uint8)
    order = [3, 0, 4, 1, 2]  # index k holds class order[k]'s colour
    swapped = _palette_png(tmp_path / "optimised.png", np.array(order, np.uint8)[label],
                           [CLASS_COLOURS[order.index(k)] for k in range(5)])
    text = _message(load_label, swapped, (8, 12), 5, 255, palette=CLASS_COLOURS)
    assert "class colours under other indices" in text and "index 0 has class 1's colour" in text
    assert str(swapped) in text and "palette in class order" in text and "reorder `classes`" in text
    assert load_label(swapped, (8, 12), 5, 255).shape == (8, 12)  # without the classes' colours: by index


def test_a_jpeg_label_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "label.jpg"
    Image.fromarray(RNG.integers(0, 5, size=(8, 12), dtype=np.uint8)).save(path, quality=95)
    text = _message(load_label, path, (8, 12), 5, 255)
    assert "JPEG" in text and "PNG" in text


def test_label_resize_is_nearest(tmp_path: Path) -> None:
    label = np.kron(RNG.integers(0, 9, size=(6, 10), dtype=np.uint8), np.ones((4, 4), np.uint8))
    path = write_png(tmp_path / "l.png", label)
    small = load_label(path, (12, 20), 9, 9)
    assert small.shape == (12, 20) and set(np.unique(small)) <= set(np.unique(label))
    assert np.array_equal(small, label[::2, ::2])


def test_label_resize_takes_one_source_pixel_per_pixel_at_any_factor(tmp_path: Path) -> None:
    """Per-pixel random ids shrunk by 24/10 x 40/17 (windows across pixel edges, unlike the blocks above): each
    output pixel is the id of the source pixel under its centre, never a blend of ids."""
    label = RNG.integers(0, 9, size=(24, 40), dtype=np.uint8)
    small = load_label(write_png(tmp_path / "l.png", label), (10, 17), 9, 9)
    rows = ((np.arange(10) + 0.5) * 24 / 10).astype(int)
    cols = ((np.arange(17) + 0.5) * 40 / 17).astype(int)
    assert np.array_equal(small, label[np.ix_(rows, cols)])


def test_colour_label_is_rejected(tmp_path: Path) -> None:
    path = write_png(tmp_path / "rgb_label.png", _rgb())
    text = _message(load_label, path, (24, 40), 9, 9)
    assert "single-channel" in text and "'RGB'" in text and "colour-coded" in text


def test_class_ids_written_into_three_equal_channels_are_named_so(tmp_path: Path) -> None:
    label = RNG.integers(0, 9, size=(24, 40), dtype=np.uint8)
    path = write_png(tmp_path / "grey_rgb.png", np.repeat(label[..., None], 3, axis=2))  # mode RGB, R = G = B
    text = _message(load_label, path, (24, 40), 9, 9)
    assert "three channels are equal" in text and "mode L" in text


def test_a_label_map_cropped_or_padded_is_refused_a_scaled_one_is_not() -> None:
    from g2a.data.images import check_label_size

    check_label_size((432, 768), (216, 384), None, Path("l.png"))  # half the size: resized like any other
    check_label_size((1080, 1920), (270, 480), None, Path("l.png"))
    for cropped in ((1072, 1920), (432, 760)):  # within 1 % of the proportions, yet pixels off their image's
        with pytest.raises(DataError, match="not one scaled by a single factor"):
            check_label_size((1080, 1920) if cropped[1] == 1920 else (432, 768), cropped, None, Path("l.png"))


def test_out_of_range_values_are_listed(tmp_path: Path) -> None:
    label = RNG.integers(0, 9, size=(24, 40), dtype=np.uint8)
    label[0, :3] = [9, 12, 200]  # 9 is the ignore index: allowed
    path = write_png(tmp_path / "bad.png", label)
    text = _message(load_label, path, (24, 40), 9, 9)
    assert text.startswith(f"{path}: label values 12, 200 are neither class ids 0..8 nor the ignore index 9")
    assert np.array_equal(decode_label(path, 201, 255), label)


def test_sixteen_bit_values_above_255_are_rejected(tmp_path: Path) -> None:
    label = np.zeros((24, 40), np.uint16)
    label[3, 3] = 300
    text = _message(load_label, write_png(tmp_path / "wide.png", label), (24, 40), 13, 255)
    assert "label values 300 " in text


def test_ignore_pixels_are_kept(tmp_path: Path) -> None:
    label = np.full((24, 40), 255, np.uint8)
    label[:, :5] = 12
    assert set(np.unique(load_label(write_png(tmp_path / "l.png", label), (24, 40), 13, 255))) == {12, 255}


def test_image_label_size_mismatch(tmp_path: Path) -> None:
    image = write_png(tmp_path / "img.png", _rgb((24, 40)))
    label = write_png(tmp_path / "lbl.png", np.zeros((24, 48), np.uint8))
    text = _message(load_pair, image, label, (12, 20), 9, 9)
    assert text.startswith(f"{label}: label is 48x24 px but its image {image} is 40x24 px")


def test_pair_without_label(tmp_path: Path) -> None:
    frame = load_pair(write_png(tmp_path / "img.png", _rgb((24, 40))), None, (12, 20), 9, 9)
    assert frame.image.shape == (12, 20, 3) and frame.label is None
    assert frame.stored_hw == (24, 40) and frame.label_stored_hw is None


def test_pair_records_the_stored_sizes(tmp_path: Path) -> None:
    """A label map stored at half its image's size: both stored sizes come back (prepare's log counts them)."""
    image = write_png(tmp_path / "img.png", _rgb((24, 40)))
    frame = load_pair(image, write_png(tmp_path / "lbl.png", np.zeros((12, 20), np.uint8)), (6, 10), 9, 9)
    assert frame.label is not None and frame.label.shape == (6, 10) and frame.image.shape == (6, 10, 3)
    assert (frame.stored_hw, frame.label_stored_hw) == ((24, 40), (12, 20))
