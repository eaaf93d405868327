"""Model checkpoints that hold only tensors and JSON metadata: nothing in them is ever unpickled as code.

A g2a checkpoint is written atomically as a safetensors file (default) whose metadata holds one key,
`g2a`: a JSON object {"format", "provenance"} (one key, because safetensors writes its metadata in hash
order: several keys would make identical checkpoints differ in bytes), or, with fmt="torch", as a torch
file holding only {"g2a_format": str, "state_dict": {name: tensor}, "provenance_json": str}, which
`torch.load(weights_only=True)` reads without executing anything. `load_checkpoint` sniffs the format
from the file's first bytes and refuses anything else: a pickle with Python objects in it, a foreign tensor
file, a truncated or random file.

Provenance (see `checkpoint_provenance`) records g2a_kind="checkpoint", the code version, the config (and its
hash), the input hashes, the seed, the class count and names and the data set, so that `check_compatible`
can reject a checkpoint made for another data set or class list.
"""

from __future__ import annotations

import json
import pickle
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import safetensors
import safetensors.torch
import torch

from g2a.errors import G2AError, NotG2AOutputError, StaleInputError
from g2a.io import atomic_path
from g2a.provenance import provenance_attrs

FORMAT = "g2a-checkpoint/1"
SAFETENSORS_KEY = "g2a"


def _g2a_header(metadata: Mapping[str, str]) -> dict[str, Any] | None:
    """The g2a header of a safetensors file's metadata, or None if it is not a g2a checkpoint."""
    try:
        header = json.loads(metadata.get(SAFETENSORS_KEY, ""))
    except json.JSONDecodeError:
        return None
    if not isinstance(header, dict) or header.get("format") != FORMAT or "provenance" not in header:
        return None
    return header
KIND = "checkpoint"
REQUIRED_PROVENANCE: tuple[str, ...] = (
    "g2a_kind", "g2a_version", "config_json", "config_sha256", "inputs_json",
    "seed", "num_classes", "classes", "dataset",
)
CheckpointFormat = Literal["safetensors", "torch"]
_MAX_HEADER = 100 * 2**20
_REFUSE_PICKLE = ("not a g2a checkpoint: the file holds Python objects besides tensors; "
                  "refusing to unpickle arbitrary objects")


def checkpoint_provenance(*, config: Any, inputs: Mapping[str, str], seed: int, num_classes: int,
                          classes: Sequence[str], dataset: str, **extra: Any) -> dict[str, Any]:
    """The provenance dict of a checkpoint (provenance_attrs of kind "checkpoint" plus model facts).

    `extra` adds JSON-serialisable fields (e.g. height=3, stage=2, iterations=...).
    """
    if len(classes) != num_classes:
        raise ValueError(f"{len(classes)} class names given for num_classes={num_classes}")
    provenance: dict[str, Any] = dict(provenance_attrs(kind=KIND, config=config, inputs=dict(inputs)))
    provenance.update(seed=int(seed), num_classes=int(num_classes), classes=list(classes),
                      dataset=str(dataset))
    provenance.update(extra)
    return provenance


def _validate_provenance(provenance: Any, path: Path | None) -> dict[str, Any]:
    if not isinstance(provenance, dict):
        raise G2AError("not a g2a checkpoint: its provenance is not a JSON object", path=path,
                       fix="give a checkpoint `g2a train` wrote, or retrain it (snakemake does)")
    missing = [key for key in REQUIRED_PROVENANCE if key not in provenance]
    if missing:
        raise G2AError(f"not a g2a checkpoint: provenance lacks {', '.join(missing)}", path=path,
                       fix="build provenance with g2a.models.checkpoint_provenance")
    if provenance["g2a_kind"] != KIND:
        raise G2AError(f"not a g2a checkpoint: g2a_kind is {provenance['g2a_kind']!r}, not {KIND!r}",
                       path=path, fix="give a checkpoint `g2a train` wrote, or retrain it (snakemake does)")
    return provenance


def _validate_state(state: Any, path: Path | None, what: str = "a g2a checkpoint") -> dict[str, torch.Tensor]:
    fix = ("give a checkpoint `g2a train` wrote, or retrain it (snakemake does)" if what == "a g2a checkpoint"
           else "give a file that holds a state dict (parameter name -> tensor)")
    if not isinstance(state, Mapping) or not state:
        raise G2AError(f"not {what}: no state dict of tensors", path=path, fix=fix)
    for name, value in state.items():
        if not isinstance(name, str) or not isinstance(value, torch.Tensor):
            raise G2AError(f"not {what}: state entry {name!r} is not a named tensor", path=path, fix=fix)
    return dict(state)


def save_checkpoint(path: str | Path, model_state: Mapping[str, torch.Tensor], provenance: Mapping[str, Any],
                    fmt: CheckpointFormat = "safetensors") -> Path:
    """Write `model_state` (name -> tensor) and `provenance` to `path` atomically; return the path.

    Tensors are stored on the CPU, contiguous, with their dtype (bitwise round trip).
    """
    path = Path(path)
    provenance = _validate_provenance(dict(provenance), None)
    provenance_json = json.dumps(provenance, sort_keys=True)
    state = _validate_state(model_state, None)
    # a fresh contiguous CPU copy of every tensor: no shared storage (safetensors refuses it), no views
    tensors = {name: value.detach().to("cpu", copy=True).contiguous() for name, value in state.items()}
    with atomic_path(path) as tmp:
        if fmt == "safetensors":
            header = json.dumps({"format": FORMAT, "provenance": provenance}, sort_keys=True)
            safetensors.torch.save_file(tensors, tmp, metadata={SAFETENSORS_KEY: header})
        elif fmt == "torch":
            torch.save({"g2a_format": FORMAT, "state_dict": tensors, "provenance_json": provenance_json}, tmp)
        else:
            raise ValueError(f"unknown checkpoint format {fmt!r} (safetensors or torch)")
    return path


def _sniff(path: Path) -> str:
    """'safetensors', 'torch' (zip or legacy pickle) or 'unknown', from the file's first bytes."""
    with open(path, "rb") as handle:
        head = handle.read(9)
    # safetensors: u64 little-endian header length, then the JSON header (a truncated file still matches,
    # so that its reader reports the truncation)
    if len(head) == 9 and head[8:9] == b"{" and int.from_bytes(head[:8], "little") < _MAX_HEADER:
        return "safetensors"
    if head[:4] == b"PK\x03\x04" or head[:1] == b"\x80":
        return "torch"
    return "unknown"


def _read_safetensors(path: Path) -> tuple[dict[str, torch.Tensor], dict[str, str]]:
    try:
        with safetensors.safe_open(str(path), framework="pt") as handle:
            metadata = handle.metadata() or {}
        tensors = safetensors.torch.load_file(str(path))
    except (safetensors.SafetensorError, OSError, ValueError) as error:
        raise G2AError(f"unreadable or truncated safetensors file ({error})", path=path,
                       fix="re-create it (delete it so the pipeline rebuilds it)") from None
    return tensors, metadata


def _read_torch(path: Path) -> Any:
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise G2AError(_REFUSE_PICKLE, path=path,
                       fix="only load files written by g2a or plain tensor state dicts") from None
    except (RuntimeError, EOFError, OSError, ValueError, KeyError) as error:
        raise G2AError(f"unreadable or truncated torch file ({type(error).__name__}: {error})", path=path,
                       fix="re-create it (delete it so the pipeline rebuilds it)") from None


def _require_file(path: Path, what: str) -> None:
    if not path.is_file():
        raise G2AError(f"{what} not found", path=path, fix="check the path (or run the stage that makes it)")


def load_checkpoint(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """(state_dict on the CPU, provenance dict) of a g2a checkpoint; G2AError for anything else."""
    path = Path(path)
    _require_file(path, "checkpoint")
    kind = _sniff(path)
    if kind == "safetensors":
        tensors, metadata = _read_safetensors(path)
        header = _g2a_header(metadata)
        if header is None:
            raise NotG2AOutputError("not a g2a checkpoint: a safetensors file without g2a's metadata", path=path,
                           fix="pass it as a model weights_file instead")
        provenance_json = json.dumps(header["provenance"])
    elif kind == "torch":
        content = _read_torch(path)
        if not isinstance(content, dict) or content.get("g2a_format") != FORMAT:
            raise NotG2AOutputError("not a g2a checkpoint: a torch file without g2a's metadata", path=path,
                           fix="pass it as a model weights_file instead")
        tensors, provenance_json = content.get("state_dict"), content.get("provenance_json")
        if not isinstance(provenance_json, str):
            raise G2AError("not a g2a checkpoint: provenance_json missing", path=path,
                           fix="give a checkpoint `g2a train` wrote, or retrain it (snakemake does)")
    else:
        raise NotG2AOutputError("not a g2a checkpoint (neither a safetensors nor a torch file)", path=path,
                                fix="give a checkpoint `g2a train` wrote (results/<ds>/ours/N<i>.pt)")
    try:
        provenance = json.loads(provenance_json)
    except json.JSONDecodeError:
        raise G2AError("not a g2a checkpoint: its provenance is not valid JSON", path=path,
                       fix="give a checkpoint `g2a train` wrote, or retrain it (snakemake does)") from None
    return _validate_state(tensors, path), _validate_provenance(provenance, path)


def read_weights_file(path: str | Path) -> dict[str, torch.Tensor]:
    """A state dict (name -> tensor) from a g2a checkpoint, a .safetensors file or a torch .pth/.pt file.

    Torch files are read with weights_only=True; a top-level {"state_dict": ...} or {"model": ...} wrapper
    is unwrapped. Nothing is ever unpickled as code.
    """
    path = Path(path)
    _require_file(path, "weights file")
    kind = _sniff(path)
    if kind == "safetensors":
        tensors, metadata = _read_safetensors(path)
        return _validate_state(tensors, path, "a weights file")
    if kind == "torch":
        content = _read_torch(path)
        if isinstance(content, dict) and content.get("g2a_format") == FORMAT:
            return load_checkpoint(path)[0]
        if isinstance(content, dict):
            for wrapper in ("state_dict", "model"):
                if isinstance(content.get(wrapper), Mapping):
                    content = content[wrapper]
                    break
        if not isinstance(content, Mapping):
            raise G2AError("weights file holds no state dict", path=path,
                           fix="give a file that holds a state dict (parameter name -> tensor)")
        return _validate_state(content, path, "a weights file")
    raise G2AError("not a weights file (neither a safetensors nor a torch file)", path=path,
                   fix="give a .safetensors or .pth/.pt state dict")


def _class_list(classes: Any) -> list[str] | None:
    """Class names stored as a list or as a JSON string of a list."""
    if isinstance(classes, str):
        try:
            classes = json.loads(classes)
        except json.JSONDecodeError:
            return None
    return [str(name) for name in classes] if isinstance(classes, list) else None


def check_compatible(provenance: Mapping[str, Any], num_classes: int, dataset: str,
                     classes: Sequence[str] | None = None, path: str | Path | None = None) -> None:
    """StaleInputError unless the checkpoint was made for `dataset` with `num_classes` (and `classes`)."""
    problems = []
    if provenance.get("dataset") != dataset:
        problems.append(f"data set {provenance.get('dataset')!r} instead of {dataset!r}")
    if provenance.get("num_classes") != num_classes:
        problems.append(f"{provenance.get('num_classes')} classes instead of {num_classes}")
    elif classes is not None and _class_list(provenance.get("classes")) != list(classes):
        problems.append(f"classes {_class_list(provenance.get('classes'))} instead of {list(classes)}")
    if problems:
        raise StaleInputError(
            f"checkpoint was made for {', '.join(problems)}", path=path,
            fix="delete this checkpoint (and what was made from it) so that it is retrained for this "
                "data set",
        )


def load_trained_state(model: torch.nn.Module, state: Mapping[str, torch.Tensor], path: str | Path) -> None:
    """Load a checkpoint's weights into `model`; StaleInputError naming the checkpoint where they do not fit
    (another network than its record says, or than the one it is to start)."""
    try:
        model.load_state_dict(state)
    except RuntimeError as error:
        detail = " ".join(str(error).split())[:300]
        raise StaleInputError(f"the checkpoint's weights do not fit this network ({detail})", path=path,
                              fix="retrain it with this g2a and `model:` (delete it: snakemake retrains it)") from None
