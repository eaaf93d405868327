"""Read the CSV frame lists of the AirSim-Drone and AIRs-Street layouts into FrameRefs.

A list has no header and one row per frame: the image path, then (for a labelled list) the label path.
A path is looked for under the data set root, under the list's `base` folder and beside the list (one that
names files in two of them is an error naming both, not the first one's): the AirSim-Drone lists `car00.csv`, `uavXX.csv` lie at the root, but the public code reads their rows as
relative to the sequence folder (`car00/`, `uavXX/`: the layout's default `base`), and its test list's
rows as relative to `test/`. An absolute path that is a file is that file, else it is looked for under those
folders (the public code joins paths as text); a row written with backslashes is tried with slashes too. The test list, not found where the config
puts it, is looked for at the root by its file name (the public code reads it as `uav_test2.csv` there).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

from g2a.data.spec import DatasetSpec, FrameList
from g2a.errors import DataError

DATA_FIX = (
    "put the data set there (README, \"Data\") or point `root` in the config at it; "
    "the synthetic default (`g2a synth`) needs no download"
)


@dataclass(frozen=True)
class FrameRef:
    """One frame of a list: resolved image and label files, and the image path as the CSV lists it."""

    image: Path
    label: Path | None
    listed: str
    row: int = 0  # 1-based row number in the CSV


def check_root(spec: DatasetSpec) -> Path:
    """The data set root, or a DataError saying where to put the data set."""
    root = Path(spec.root)
    if not root.is_dir():
        raise DataError(f"data set {spec.name!r}: root folder does not exist", path=root, fix=DATA_FIX)
    return root


def csv_path(spec: DatasetSpec, fl: FrameList) -> Path:
    """Where the CSV of a frame list lies: `csv` under the root; for the test list missing there, a file of its
    name at the root itself (any other list is where the config says, or missing)."""
    listed, at_root = Path(spec.root) / fl.csv, Path(spec.root) / Path(fl.csv).name
    return at_root if fl == spec.test and not listed.is_file() and at_root.is_file() else listed


def listed_csv(spec: DatasetSpec, fl: FrameList) -> str:
    """The list's CSV as read (`csv_path`), relative to the data set root where it lies under it."""
    path = csv_path(spec, fl)
    return str(path.relative_to(spec.root)) if path.is_relative_to(spec.root) else str(path)


def missing_list_error(spec: DatasetSpec, fl: FrameList) -> DataError:
    """The error for a frame list whose CSV is not where the layout or the config puts it."""
    return DataError(
        f"frame list {fl.name!r} of data set {spec.name!r} not found",
        path=csv_path(spec, fl),
        fix=f"check that the {spec.layout} layout's lists are under {spec.root} (README, \"Data\") "
        "or name the CSV in the config"
        + ("; a height without labelled evaluation frames takes `eval: null`"
           if any(h.eval == fl for h in spec.heights) and all(h.train != fl for h in spec.heights) else ""),
    )


def read_frame_list(spec: DatasetSpec, fl: FrameList) -> list[FrameRef]:
    """Parse and check one frame list: every row resolves to existing files; an empty list is an error."""
    root = check_root(spec)
    path = csv_path(spec, fl)
    if not path.is_file():
        raise missing_list_error(spec, fl)
    rows = _read_rows(path)
    if not rows:
        raise DataError(
            f"frame list {fl.name!r} is empty (no frames)",
            path=path,
            fix="list one frame per row (image path, then label path) or remove the sequence from the config",
        )
    bases = _search_folders(root, fl, path)
    refs, missing = [], []
    for number, cells in rows:
        try:
            refs.append(_frame_ref(fl, path, number, cells, bases))
        except _MissingFile as error:
            missing.append(error)
    if missing:
        raise _missing_files(missing, len(rows), path)
    return refs


class _MissingFile(DataError):
    """A row naming a file that is not there (collected, so one error names every such row of a list)."""

    def __init__(self, number: int, message: str, path: Path) -> None:
        super().__init__(message, path=path)
        self.number = number


def _missing_files(missing: list[_MissingFile], rows: int, csv_file: Path) -> DataError:
    """One error for every row of a list whose file is missing: the first in full, the others' row numbers."""
    first = missing[0]
    text = first.message + (" (lists have no header row)" if len(missing) == 1 and first.number == 1 else "")
    if len(missing) > 1:
        others = [str(error.number) for error in missing[1:]]
        shown = ", ".join(others[:10]) + (f" and {len(others) - 10} more" if len(others) > 10 else "")
        text += f"; {len(missing)} of its {rows} rows name missing files (also rows {shown})"
    fix = ("restore the files (is the sequence folder complete?) or remove those rows from the list; if the "
           "list's paths are relative to another folder, name it as the list's `base` in the config")
    if len(missing) == rows:
        fix = ("no row's files are there: if the list's paths are relative to another folder, name it as the "
               "list's `base` in the config; else restore the sequence folder")
    return DataError(text, path=csv_file, fix=fix)


def _read_rows(path: Path) -> list[tuple[int, list[str]]]:
    """(row number, stripped cells) of every non-blank row of a CSV file."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as handle:
            lines = list(csv.reader(handle))
    except (OSError, UnicodeDecodeError, csv.Error) as error:
        raise DataError(f"cannot read the frame list ({error})", path=path,
                        fix="write it as a UTF-8 CSV without header") from None
    rows = []
    for number, cells in enumerate(lines, start=1):
        cells = [cell.strip() for cell in cells]
        while cells and not cells[-1]:
            cells.pop()
        if cells:
            rows.append((number, cells))
    return rows


def _search_folders(root: Path, fl: FrameList, csv_file: Path) -> list[Path]:
    """Folders a relative path of the list may be relative to, in the order they are tried."""
    folders = [root]
    for extra in (root / fl.base if fl.base else None, csv_file.parent):
        if extra is not None and extra not in folders:
            folders.append(extra)
    return folders


def _frame_ref(fl: FrameList, csv_file: Path, number: int, cells: list[str], bases: list[Path]) -> FrameRef:
    """The FrameRef of one CSV row, or a DataError naming the list, the row and what is wrong."""
    wanted = "2 columns (image, label)" if fl.labelled else "1 column (image) or 2 (image, label)"
    if len(cells) > 2 or (fl.labelled and len(cells) != 2) or any(not cell for cell in cells):
        separator = _separator_hint(cells[0]) if len(cells) == 1 else ""
        raise DataError(
            f"row {number} has {len(cells)} column(s) {cells!r}{separator}; "
            f"a {'labelled' if fl.labelled else 'unlabelled'} list needs {wanted}",
            path=csv_file,
            fix="write one frame per row without header"
            + (", or mark an image-only list `labelled: false` in the config" if fl.labelled else ""),
        )
    image = _resolve(cells[0], bases, csv_file, number, "image")
    label = _resolve(cells[1], bases, csv_file, number, "label") if fl.labelled else None
    return FrameRef(image=image, label=label, listed=cells[0], row=number)


def _separator_hint(cell: str) -> str:
    """A note for a cell holding a separator other than the comma, as a list written with ';' or tabs has."""
    return next((f" (separated by {sep!r}? the lists are comma-separated)" for sep in (";", "\t") if sep in cell), "")


def _resolve(listed: str, bases: list[Path], csv_file: Path, number: int, kind: str) -> Path:
    """The existing file a listed path names under the base folders (a path written with backslashes, as on
    Windows, with slashes too; one with a leading slash also under the bases, as the public code joins them as
    text); a path that names files under two of them is an error, not the first one's (an absolute path that
    is a file is that file)."""
    form = listed.replace("\\", "/")  # the slash form (the same where the row has no backslash)
    absolute = Path(form).is_absolute()
    candidates = [Path(listed)] if Path(listed).is_absolute() else [base / listed for base in bases]
    if form != listed or absolute:
        candidates += [Path(form)] if absolute and form != listed else []
        candidates += [base / form.lstrip("/") for base in bases]
    found = [candidate for candidate in dict.fromkeys(candidates) if candidate.is_file()]
    if absolute and found and found[0] in (Path(listed), Path(form)):  # the absolute path itself: as written
        return found[0]
    if len(found) > 1 and len({candidate.resolve() for candidate in found}) > 1:  # which one did the row mean?
        raise DataError(f"row {number}: {kind} file {listed!r} is found under more than one folder: "
                        f"{', '.join(map(str, found))}", path=csv_file,
                        fix="write the row so that it names one file (relative to the data set root, or to the "
                            "list's base: folder where the root holds no file of that path)")
    if found:
        return found[0]
    # the folder to name: of the path as written (an absolute one's own), not of a form tried for it
    missing_dir = _missing_folder([Path(form)] if absolute else [base / form for base in bases])
    detail = f"; folder {missing_dir} does not exist" if missing_dir is not None else ""
    detail += _separator_hint(listed)
    looked = ("as an absolute path, then under " if absolute else "looked under ") + ", ".join(map(str, bases))
    raise _MissingFile(number, f"row {number}: {kind} file {listed!r} not found ({looked}){detail}", csv_file)


def _missing_folder(candidates: list[Path]) -> Path | None:
    """First missing folder of the candidate that gets furthest; None if some candidate's folder exists."""
    best: Path | None = None
    best_depth = -1
    for candidate in candidates:
        missing = next((p for p in reversed(candidate.parents) if not p.exists()), None)
        if missing is None:
            return None
        if len(missing.parts) > best_depth:
            best, best_depth = missing, len(missing.parts)
    return best
