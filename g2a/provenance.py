"""Where an output came from: code version, config hash and input hashes."""

from __future__ import annotations

import functools
import hashlib
import json
import subprocess
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from g2a import __version__
from g2a.io import sha256_text

_PACKAGE_DIR = Path(__file__).resolve().parent
PNG_PROVENANCE_KEY = "g2a provenance"  # the text chunk of a figure's PNG that holds its provenance
CSV_PROVENANCE_PREFIX = "# g2a provenance: "  # the first line of a CSV output that holds its provenance


def provenance_line(attrs: Mapping[str, Any]) -> str:
    """The first line of a CSV output (an eval, a table, a curve): its provenance as JSON after a `#`."""
    return f"{CSV_PROVENANCE_PREFIX}{json.dumps(dict(attrs), sort_keys=True)}\n"


def png_text(attrs: Mapping[str, Any] | None) -> dict[str, str]:
    """The text chunk of a PNG output (a figure, the montage) holding its provenance (none without one)."""
    return {PNG_PROVENANCE_KEY: json.dumps(dict(attrs), sort_keys=True)} if attrs else {}


@functools.cache
def git_commit() -> str | None:
    """The commit of the checkout g2a runs from (with '-dirty' if g2a/ has changes), or None."""
    try:
        top = subprocess.run(
            ["git", "-C", str(_PACKAGE_DIR), "rev-parse", "--short=12", "HEAD"],
            capture_output=True, text=True, check=True, timeout=5,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(_PACKAGE_DIR), "status", "--porcelain", "--", str(_PACKAGE_DIR)],
            capture_output=True, text=True, check=True, timeout=5,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{top}-dirty" if dirty else top


def code_version() -> str:
    """g2a's version, with the git commit when running from a checkout (e.g. '0.1.0+3f2a9c1d0e4b')."""
    commit = git_commit()
    return f"{__version__}+{commit}" if commit else __version__


# sources whose change reruns a rule kind (README, "What triggers a rerun"): what its command runs, its command
# module (g2a/commands/<command>.py, which resolves the job's options) included
_RUNTIME = ["commands/runtime.py", "device.py"]  # a network's threads, device and precision
RULE_SOURCES = {
    # spec.py: the sequences and lists it renders; shares.py: the class shares its manifest gives
    "synth": ["synth", "data/spec.py", "data/shares.py", "commands/synth.py", "commands/common.py"],
    # what `g2a prepare` runs (data/prepare.py's imports), not the montage or palette helpers beside it
    "prepare": ["data/prepare.py", "data/images.py", "data/layouts.py", "data/spec.py", "data/store.py", "io.py",
                "commands/prepare.py", "commands/common.py"],
    "inspect": ["data/inspect.py", "data/images.py", "data/layouts.py", "data/spec.py", "data/palette.py",
                "data/shares.py", "commands/inspect.py", "commands/common.py"],
    # train/settings.py: the network a checkpoint is rebuilt as (model_settings)
    "pseudolabel": ["pseudolabel.py", "inference.py", "models", "augment.py", "data/shard.py", "data/store.py",
                    "train/settings.py", "commands/pseudolabel.py", *_RUNTIME],
    "train": ["train", "models", "mixview.py", "losses.py", "augment.py", "data/shard.py", "data/store.py",
              "distributed.py", "commands/train.py", *_RUNTIME],
    "eval": ["evaluate.py", "metrics.py", "inference.py", "models", "augment.py", "data/store.py",
             "train/settings.py", "commands/eval.py", *_RUNTIME],
    "shard_quality": ["evaluate.py", "metrics.py", "data/shard.py", "data/store.py", "report.py",
                      "commands/eval_shards.py", "commands/common.py"],
    # the paper's tables and figures, and the report's: what reads eval CSVs and draws (the qualitative figure
    # also predicts, so its rule hashes "eval" too)
    "tables": ["paper.py", "claims.py", "figures.py", "report.py", "metrics.py", "data/palette.py",
               "commands/paper.py", "commands/plot.py"],
}


def source_hash(kind: str) -> str:
    """Hash of the g2a sources that decide what a rule of `kind` computes (`RULE_SOURCES`)."""
    digest = hashlib.sha256()
    for entry in RULE_SOURCES[kind]:
        path = _PACKAGE_DIR / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(str(file.relative_to(_PACKAGE_DIR)).encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()[:16]


# which sources decide an output kind (for its record; the rules' own params use `source_hash` directly)
KIND_SOURCES = {"frame_store": "prepare", "label_shard": "pseudolabel", "checkpoint": "train", "eval": "eval",
                "shard_quality": "shard_quality", "table": "tables", "training_curve": "train",
                "inspect": "inspect"}


@functools.cache
def recorded_source_hash(kind: str) -> str:
    """`source_hash(kind)` as first read in this process: an output written at a job's end records the code
    that ran, not an edit made meanwhile (see `freeze_code_identity`)."""
    return source_hash(kind)


def freeze_code_identity() -> None:
    """Read the commit and every kind's source hash now, at a command's start, for the records it writes."""
    git_commit()
    for kind in RULE_SOURCES:
        recorded_source_hash(kind)


def config_hash(config: Any) -> str:
    """A stable hash of a JSON-serialisable config fragment (key order does not matter)."""
    return sha256_text(json.dumps(config, sort_keys=True, default=str))


def provenance_attrs(*, kind: str, config: Any, inputs: dict[str, str]) -> dict[str, str]:
    """The attributes every g2a output records: kind, code version (and the hash of the sources deciding the
    kind, which tells one uncommitted edit from another), config (and its hash), input hashes."""
    return {
        "g2a_kind": kind,
        "g2a_version": code_version(),
        **({"code_sha256": recorded_source_hash(KIND_SOURCES[kind])} if kind in KIND_SOURCES else {}),
        "config_json": json.dumps(config, sort_keys=True, default=str),
        "config_sha256": config_hash(config),
        "inputs_json": json.dumps(inputs, sort_keys=True),
    }


def table_provenance(config: Any, inputs: Sequence[str | Path], sources: Sequence[str] = ("tables",)) -> dict[str, str]:
    """What a table or figure records (kind "table"): the options it was made with and the files it read, each
    by the hash `g2a provenance` checks (an HDF5 store's content hash, else the file's bytes); `code_sha256`
    over the `sources` kinds its rule hashes (the qualitative figure's predictions add "eval")."""
    from g2a.trace import current_hash

    attrs = provenance_attrs(kind="table", config=config,
                             inputs={str(path): current_hash(Path(path)) or "missing" for path in inputs})
    if tuple(sources) != ("tables",):
        attrs["code_sha256"] = sha256_text(" ".join(recorded_source_hash(kind) for kind in sources))[:16]
    return attrs
