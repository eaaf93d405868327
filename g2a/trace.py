"""`g2a provenance FILE`: what made an output, back to the raw data, each input's recorded hash checked against
the file now (a checkpoint's or CSV's bytes; an HDF5 store's or shard's content hash as the file records it,
or, with --verify, recomputed from its arrays); an input damaged since is shown as CHANGED (now unreadable)
and the trace goes on."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from g2a.errors import DataError, G2AError, NotG2AOutputError
from g2a.io import sha256_file


@dataclass
class Record:
    """What one output says about itself."""

    path: Path
    kind: str
    version: str
    config_sha256: str
    inputs: dict[str, str] = field(default_factory=dict)  # input path -> hash recorded when it was made
    details: dict[str, Any] = field(default_factory=dict)


def _h5_attrs(path: Path) -> dict[str, Any]:
    import h5py

    from g2a.data.store import plain_attrs

    with h5py.File(path, "r") as handle:
        return plain_attrs(handle)


def _recorded_h5_attrs(path: Path) -> dict[str, Any]:
    """`_h5_attrs`, a file that is not HDF5 (truncated, empty, another kind) a DataError naming it."""
    try:
        return _h5_attrs(path)
    except OSError as error:  # h5py's
        raise DataError(f"not a readable HDF5 file ({error})", path=path,
                        fix="it is damaged or not a g2a frame store or shard: rebuild it (snakemake does)") from None


def read_record(path: Path) -> Record:
    """The provenance an output file records (frame store, label shard, checkpoint or eval CSV)."""
    if path.is_dir():
        raise G2AError("is a directory", path=path, fix="name one output file in it")
    if not path.is_file():
        raise G2AError("file not found", path=path, fix="check the path (an output of g2a, under results/)")
    try:
        return _read_record(path)
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError) as error:  # json's: ValueErrors;
        # TypeError: a record that is JSON but not an object
        raise G2AError(f"cannot read its provenance ({type(error).__name__}: {error})", path=path,
                       fix="it is damaged or not a g2a output: delete it and let snakemake rebuild it") from None


def _read_record(path: Path) -> Record:
    if path.suffix == ".h5":
        attrs = _h5_attrs(path)
        if attrs.get("g2a_kind") == "frame_store":
            details = {k: attrs.get(k) for k in ("dataset", "list", "source_root", "source_csv", "source_sha256")}
            return Record(path, "frame_store", str(attrs.get("g2a_version")), "", {}, details)
        details = {k: attrs.get(k) for k in ("height", "dataset") if k in attrs}
        return Record(path, str(attrs.get("g2a_kind")), str(attrs.get("g2a_version")),
                      str(attrs.get("config_sha256", "")), json.loads(attrs.get("inputs_json", "{}")), details)
    if path.suffix in (".csv", ".png", ".json"):
        attrs = json.loads(_text_record(path))
        return Record(path, attrs["g2a_kind"], attrs["g2a_version"], attrs["config_sha256"],
                      json.loads(attrs["inputs_json"]))
    from g2a.models import load_checkpoint

    _, attrs = load_checkpoint(path)
    details = {k: attrs.get(k) for k in ("stage", "dataset", "seed", "iterations", "trained_on") if k in attrs}
    return Record(path, "checkpoint", attrs["g2a_version"], attrs["config_sha256"],
                  json.loads(attrs["inputs_json"]), details)


def _text_record(path: Path) -> str:
    """The provenance JSON of a CSV (its first `#` line), of a PNG (its text chunk) or of a JSON summary (its
    `provenance` key)."""
    if path.suffix == ".json":
        summary = json.loads(path.read_text())
        if not isinstance(summary, dict) or "provenance" not in summary:
            raise NotG2AOutputError("JSON file has no g2a provenance", path=path,
                                    fix="give a summary g2a wrote (g2a inspect --json), or rebuild it")
        return json.dumps(summary["provenance"])
    if path.suffix == ".png":
        from PIL import Image

        from g2a.provenance import PNG_PROVENANCE_KEY

        with Image.open(path) as image:
            text = getattr(image, "text", {}).get(PNG_PROVENANCE_KEY)
        if text is None:
            raise NotG2AOutputError("PNG has no g2a provenance", path=path,
                                    fix="redraw it with the g2a that made it (snakemake)")
        return text
    from g2a.provenance import CSV_PROVENANCE_PREFIX

    first = path.read_text().split("\n", 1)[0]
    if not first.startswith(CSV_PROVENANCE_PREFIX):
        raise NotG2AOutputError("CSV has no g2a provenance line", path=path,
                                fix="give a table g2a wrote (an eval CSV, a paper table), or rebuild it")
    return first.removeprefix(CSV_PROVENANCE_PREFIX)


def current_hash(path: Path, verify: bool = False) -> str | None:
    """The hash an input is recorded under: content_sha256 for HDF5 stores and shards (as the file records it,
    or with `verify` recomputed from its arrays), file bytes otherwise."""
    if not path.is_file():
        return None
    if path.suffix != ".h5":
        return sha256_file(path)
    if not verify:
        return str(_recorded_h5_attrs(path).get("content_sha256"))
    from g2a.data.shard import read_label_shard
    from g2a.data.store import read_frame_store
    from g2a.io import sha256_arrays

    if _recorded_h5_attrs(path).get("g2a_kind") == "frame_store":
        store = read_frame_store(path)
        return sha256_arrays([store.images] if store.labels is None else [store.images, store.labels])
    return sha256_arrays([read_label_shard(path).labels])


def _reason(error: Exception) -> str:
    """One line of why a file could not be read."""
    text = error.message if isinstance(error, G2AError) else f"{type(error).__name__}: {error}"
    return " ".join(text.split())[:200]


def trace(path: Path, indent: int = 0, seen: set[Path] | None = None, verify: bool = False) -> list[str]:
    """Lines describing `path` and, indented below it, each of its inputs in turn (`verify`: HDF5 inputs'
    content hashes recomputed from their arrays, a corrupted store or shard shown as CHANGED)."""
    seen = set() if seen is None else seen
    record = read_record(path)
    pad = "  " * indent
    config = f", config {record.config_sha256[:12]}" if record.config_sha256 else ""
    details = ", ".join(f"{k}={v}" for k, v in record.details.items() if v not in (None, ""))
    lines = [f"{pad}{path}  [{record.kind}, g2a {record.version}{config}{', ' + details if details else ''}]"]
    if path in seen:
        return lines
    seen.add(path)
    for input_path, recorded in record.inputs.items():
        source = Path(input_path)
        try:
            now = current_hash(source, verify)
        except (OSError, G2AError) as error:  # a damaged HDF5 input (h5py's OSError; --verify: DataError)
            lines.append(f"{pad}  {source}  [CHANGED since: now unreadable ({_reason(error)})]")
            continue
        if now is None:
            lines.append(f"{pad}  {source}  [missing now]")
            continue
        if now != recorded:
            lines.append(f"{pad}  {source}  [CHANGED since: recorded {recorded[:12]}, now {now[:12]}]")
            continue
        try:
            lines.extend(trace(source, indent + 1, seen, verify))
        except NotG2AOutputError:  # an input without a record of its own (a weights file, a list): a leaf
            lines.append(f"{pad}  {source}  [no g2a record; unchanged, sha256 {now[:12]}]")
        except G2AError as error:  # a g2a output whose record is damaged: shown, the trace goes on
            lines.append(f"{pad}  {source}  [unreadable: {error.message}]")
    if record.kind == "frame_store":
        lines.append(f"{pad}  raw data: {record.details.get('source_root')}/{record.details.get('source_csv')} "
                     f"(sha256 of list and files {str(record.details.get('source_sha256'))[:12]})")
    return lines
