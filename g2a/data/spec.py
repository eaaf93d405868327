"""A data set as the config describes it: classes, palette, ordered heights and their frame lists.

Layouts (`airsim`, `airs`) only supply the default CSV list names of each role; every name can be
overridden per height in the config, so users with their own captures write one of these layouts.
"""

from __future__ import annotations

import dataclasses
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from g2a.errors import ConfigError

LAYOUTS = ("airsim", "airs")
STORE_NAME = r"[A-Za-z0-9_.-]+"  # a frame store's name, as the Snakefile's frame_list wildcard admits


@dataclass(frozen=True)
class FrameList:
    """One CSV list of frames: the unit that `g2a prepare` turns into one HDF5 frame store."""

    name: str  # store name, e.g. "uav02" or "uav02_test_gt"
    csv: str  # path of the list, relative to the data set root
    labelled: bool  # whether the list has a label column
    base: str = ""  # folder (relative to root) that the list's paths are relative to; "" = root


@dataclass(frozen=True)
class HeightSpec:
    """One flight height h_i: its sequence, the frames it trains on and the frames it is evaluated on."""

    height: float
    sequence: str
    train: FrameList  # ground: labelled X_1; flight: unlabelled U_i (labels, if any, are never trained on)
    eval: FrameList | None  # labelled evaluation frames (None for the ground height)


@dataclass(frozen=True)
class DatasetSpec:
    """Everything g2a needs to know about a data set, built from one `datasets.<name>` config entry."""

    name: str
    root: Path
    layout: str
    classes: tuple[str, ...]
    ignore_index: int
    palette: tuple[tuple[int, int, int], ...]
    resolution: tuple[int, int]  # training resolution (H, W)
    heights: tuple[HeightSpec, ...]
    test: FrameList | None = None
    extra: dict[str, Any] = field(default_factory=dict, compare=False, hash=False)

    @property
    def num_classes(self) -> int:
        return len(self.classes)

    @property
    def ground(self) -> HeightSpec:
        return self.heights[0]

    @property
    def flight(self) -> tuple[HeightSpec, ...]:
        return self.heights[1:]

    def frame_lists(self) -> list[FrameList]:
        """Every distinct frame list (train, eval, test), in height order; shared lists appear once."""
        seen: dict[str, FrameList] = {}
        candidates = [fl for h in self.heights for fl in (h.train, h.eval) if fl is not None]
        if self.test is not None:
            candidates.append(self.test)
        for fl in candidates:
            if not re.fullmatch(STORE_NAME, fl.name):
                raise ConfigError(
                    f"data set {self.name!r}: the frame list {fl.csv!r} gives the store name {fl.name!r}, which "
                    "has characters other than letters, digits, _ . and -",
                    fix="rename the CSV file, or give the list a `name:` of those characters in the config",
                )
            if fl.name in seen and seen[fl.name] != fl:
                differ = [f"{k} {getattr(seen[fl.name], k)!r} / {getattr(fl, k)!r}" for k in ("csv", "labelled", "base")
                          if getattr(seen[fl.name], k) != getattr(fl, k)]
                raise ConfigError(
                    f"data set {self.name!r}: two different frame lists share the store name {fl.name!r} "
                    f"({', '.join(differ)})",
                    fix="give one of them its own `name:` in the config, or make the two entries the same list",
                )
            seen.setdefault(fl.name, fl)
        return list(seen.values())

    def frame_list(self, name: str) -> FrameList:
        """The frame list whose store is called `name`."""
        for fl in self.frame_lists():
            if fl.name == name:
                return fl
        known = ", ".join(fl.name for fl in self.frame_lists())
        raise ConfigError(f"data set {self.name!r} has no frame list {name!r} (known: {known})",
                          fix="name one of those (a list's store is named after its sequence or list name)")


def _list(name_or_csv: str, labelled: bool, base: str = "") -> FrameList:
    """A list by its CSV path, kept as written where it has a suffix (`.csv` added where it has none)."""
    csv = name_or_csv if Path(name_or_csv).suffix else f"{name_or_csv}.csv"
    return FrameList(name=Path(csv).stem, csv=csv, labelled=labelled, base=base)


def _default_lists(layout: str, sequence: str, is_ground: bool) -> tuple[FrameList, FrameList | None]:
    """The layout's default (train, eval) lists of one sequence, as the public data sets name them."""
    if layout == "airsim":
        # AirSim-Drone labels every frame: one two-column list per sequence serves training and evaluation;
        # the public code reads its rows relative to the sequence folder (the root is tried first).
        listed = _list(f"{sequence}.csv", labelled=True, base=sequence)  # a sequence name may hold a dot
        return listed, (None if is_ground else listed)
    if is_ground:  # AIRs-Street: 117 labelled ground frames
        return _list(f"{sequence}_labeled.csv", labelled=True), None
    return _list(f"{sequence}.csv", labelled=False), _list(f"{sequence}_test_gt.csv", labelled=True)


# what a list the config names takes, for a role the layout has no list of (an eval list of the ground view)
_LABELLED = FrameList(name="", csv="", labelled=True)


def _frame_list_from_config(entry: Any, default: FrameList, where: str) -> FrameList:
    """A list the config names (a CSV path, or a mapping with `csv` and optionally `labelled`, `base`,
    `name`); what it leaves out is `default`'s, the layout's list of that role."""
    if isinstance(entry, str):
        return _list(entry, default.labelled, default.base)
    if isinstance(entry, dict) and "csv" in entry:
        fl = _list(entry["csv"], bool(entry.get("labelled", default.labelled)), str(entry.get("base", default.base)))
        return FrameList(name=entry.get("name", fl.name), csv=fl.csv, labelled=fl.labelled, base=fl.base)
    raise ConfigError(f"{where}: expected a CSV path or a mapping with 'csv'", fix="see config/config.yaml")


def dataset_from_config(name: str, entry: dict[str, Any], base_dir: str | Path = ".") -> DatasetSpec:
    """Build the DatasetSpec of `datasets.<name>`; relative roots resolve against `base_dir`."""
    where = f"datasets.{name}"
    layout = entry.get("layout")
    if layout not in LAYOUTS:
        raise ConfigError(f"{where}.layout is {layout!r}", fix=f"use one of {', '.join(LAYOUTS)}")
    classes = tuple(entry["classes"])
    if repeated := sorted({c for c in classes if classes.count(c) > 1}):
        raise ConfigError(f"{where}.classes lists {', '.join(map(repr, repeated))} more than once (each class "
                          "names its own IoU column)", fix="give each class a name of its own")
    palette = tuple(tuple(int(c) for c in rgb) for rgb in entry["palette"])
    if len(palette) != len(classes):
        raise ConfigError(
            f"{where}.palette has {len(palette)} colours for {len(classes)} classes",
            fix="give one RGB colour per class",
        )
    ignore_index = int(entry["ignore_index"])
    if 0 <= ignore_index < len(classes):
        raise ConfigError(
            f"{where}.ignore_index {ignore_index} is a class id", fix=f"use a value >= {len(classes)}"
        )
    heights = []
    for k, item in enumerate(entry["heights"]):
        sequence = str(item["sequence"])
        train, evaluation = _default_lists(layout, sequence, is_ground=(k == 0))
        if "train" in item:
            train = _frame_list_from_config(item["train"], train, where=f"{where}.heights[{k}].train")
        if "eval" in item:  # null: no labelled evaluation frames at this height
            evaluation = None if item["eval"] is None else _frame_list_from_config(
                item["eval"], evaluation or _LABELLED, where=f"{where}.heights[{k}].eval")
        if evaluation is not None and not evaluation.labelled:
            raise ConfigError(f"{where}.heights[{k}].eval is a list without labels: nothing to score against",
                              fix="point eval at a labelled list, or set eval: null for no evaluation there")
        heights.append(HeightSpec(float(item["height"]), sequence, train, evaluation))
    _check_heights(heights, where)
    if not heights[0].train.labelled:
        raise ConfigError(f"{where}.heights[0] (the ground view) must have a labelled list",
                          fix="give the lowest height a train: list with labels (N_1 is trained on it)")
    test = None
    if entry.get("test"):
        # AirSim-Drone's test list: rows relative to test/, as the public code reads it
        default = dataclasses.replace(_LABELLED, base="test") if layout == "airsim" else _LABELLED
        test = _frame_list_from_config(entry["test"], default, where=f"{where}.test")
        if not test.labelled:
            raise ConfigError(f"{where}.test is a list without labels: nothing to score against",
                              fix="point test at a labelled list, or set test: null")
        if at := [f"{h.height:g} m" for h in heights if _csv_key(test) in {_csv_key(fl) for fl in (h.train, h.eval)
                                                                            if fl}]:
            raise ConfigError(f"{where}.test is the frame list {_csv_key(test)}, as the {at[0]} height's: the test "
                              "sequence is frames no model trained on", fix="point test at a list of its own")
        if test.name in {h.sequence for h in heights}:
            raise ConfigError(f"{where}.test is named {test.name!r}, as a height's sequence is: both would be one "
                              "column of the evaluation tables", fix="give the test list a name of its own (name:)")
    root = Path(entry["root"])
    if not root.is_absolute():
        root = Path(base_dir) / root
    resolution = tuple(int(v) for v in entry["resolution"])
    return DatasetSpec(
        name=name, root=root, layout=layout, classes=classes, ignore_index=ignore_index, palette=palette,
        resolution=(resolution[0], resolution[1]), heights=tuple(heights), test=test,
        extra={k: v for k, v in entry.items() if k not in _KNOWN_KEYS},
    )


_KNOWN_KEYS = {"layout", "root", "classes", "palette", "ignore_index", "heights", "test", "resolution"}


def _csv_key(fl: FrameList) -> str:
    """A list's CSV file and the folder its rows are read under, whatever the spelling (`a/../b.csv`,
    `./b.csv`): which frames it names."""
    return os.path.normpath(fl.csv) + (f" (rows under {os.path.normpath(fl.base)}/)" if fl.base else "")


def _check_heights(heights: list[HeightSpec], where: str) -> None:
    values = [h.height for h in heights]
    if len(values) < 2:
        raise ConfigError(f"{where}.heights lists {len(values)} height(s)",
                          fix="list the ground and at least one flight height")
    duplicates = sorted({v for v in values if values.count(v) > 1})
    if duplicates:
        raise ConfigError(
            f"{where}.heights lists height(s) {', '.join(f'{v:g} m' for v in duplicates)} more than once",
            fix="give each height once",
        )
    if values != sorted(values):
        raise ConfigError(
            f"{where}.heights are out of order ({', '.join(f'{v:g}' for v in values)})",
            fix="list heights from the ground view upwards",
        )
    owners: dict[str, float] = {}
    for h in heights:  # one height's train and eval lists may be one (AirSim-Drone labels every frame)
        for csv in {_csv_key(fl) for fl in (h.train, h.eval) if fl is not None}:
            if csv in owners:
                raise ConfigError(
                    f"{where}.heights give the frame list {csv} to {owners[csv]:g} m and {h.height:g} m: a list's "
                    "frames are one height's view", fix="give each height a list of its own frames")
            owners[csv] = h.height
    sequences = [h.sequence for h in heights]
    if shared := sorted({s for s in sequences if sequences.count(s) > 1}):
        at = ", ".join(f"{h.height:g} m" for h in heights if h.sequence == shared[0])
        raise ConfigError(
            f"{where}.heights give sequence {shared[0]!r} to {at}: a height's sequence names its column in the "
            "evaluation tables, so theirs would be one",
            fix="give each height a sequence name of its own; lists in one shared folder can say so with "
                "base: <folder> (README, Data)",
        )
