"""`g2a archive`: keep a run's small results (scores, job times, tables, what made each checkpoint) in a
folder that can be committed, laid out as `results/` is, so tables can be rebuilt after `results/` is gone.

A multi-hour experiment on a CPU spans several sessions or machines; its checkpoints and label shards are
too large to keep, but every table of the paper is computed from eval CSVs, and every cost from benchmark
files. Archiving those, the training curves and, for each checkpoint, its provenance as JSON (settings, code
version, the hashes of its inputs and its own) lets runs made on different days be merged into one folder,
which `docs/make_tables.sh` reads in place of `results/` (`G2A_RUNS=<folder>`). A file already archived is
never replaced: the same bytes are skipped, different bytes are an error naming both files.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from g2a.errors import G2AError
from g2a.io import atomic_path, sha256_file

# the files kept as they are, relative to results/<dataset>/ (glob patterns)
KEPT = ("**/eval_*.csv", "**/*.curve.csv", "**/pseudolabel_quality.csv", "benchmarks/**/*.tsv",
        "report/*.md", "report/*.csv", "report/*.png", "paper/*.md", "paper/*.csv", "paper/*.png",
        "inspect/summary.json")  # its class shares: the per-class table's (g2a paper per-class --shares)
PROVENANCE_SUFFIX = ".provenance.json"


@dataclass
class ArchiveSummary:
    """What one `archive_results` call did, as paths below the archive."""

    copied: list[Path] = field(default_factory=list)
    unchanged: list[Path] = field(default_factory=list)
    kept_archived: list[Path] = field(default_factory=list)  # other contents here, the archived ones kept

    def as_dict(self) -> dict[str, int]:
        """Counts, for printing."""
        return {"copied": len(self.copied), "unchanged": len(self.unchanged),
                "kept_archived": len(self.kept_archived)}


def _datasets(results: Path) -> list[Path]:
    """The data set folders of `results` (not its hidden folders such as .config)."""
    return sorted(p for p in results.iterdir() if p.is_dir() and not p.name.startswith("."))


def kept_files(results: Path) -> Iterator[Path]:
    """Every file of `results` (the folder holding one folder per data set) that the archive keeps as is."""
    for dataset in _datasets(results):
        found: set[Path] = set()
        for pattern in KEPT:
            found.update(p for p in dataset.glob(pattern)
                         if p.is_file() and "logs" not in p.relative_to(dataset).parts)  # not the jobs' logs
        yield from sorted(found)


def checkpoints(results: Path) -> Iterator[Path]:
    """Every finished checkpoint below `results`."""
    for dataset in _datasets(results):
        yield from sorted(p for p in dataset.glob("**/*.pt") if p.is_file())


def provenance_record(path: Path) -> dict[str, object]:
    """A checkpoint's provenance as plain JSON: settings, code version, input hashes, and its own hash."""
    from g2a.models import load_checkpoint

    _, attrs = load_checkpoint(path)
    record: dict[str, object] = {}
    for key, value in sorted(attrs.items()):
        if key.endswith("_json") and isinstance(value, str):
            record[key.removesuffix("_json")] = json.loads(value)
        else:
            record[key] = value
    record["file_sha256"] = sha256_file(path)
    return record


def _planned(results: Path, target: Path) -> list[tuple[Path, Path, bytes]]:
    """(source, destination, bytes) of every file the archive of `results` holds, below `target`."""
    planned = [(p, target / p.relative_to(results), p.read_bytes()) for p in kept_files(results)]
    for checkpoint in checkpoints(results):
        dest = target / checkpoint.relative_to(results)
        record = json.dumps(provenance_record(checkpoint), indent=1, sort_keys=True) + "\n"
        planned.append((checkpoint, dest.with_name(dest.name + PROVENANCE_SUFFIX), record.encode()))
    return planned


def archive_results(results: Path, archive: Path, keep_archived: bool = False) -> ArchiveSummary:
    """Copy the kept files of `results` and each checkpoint's provenance into `archive`/results/.

    Nothing is written if any archived file would change: a folder merges runs, it never mixes two versions.
    With `keep_archived`, such files keep their archived version instead (a job rerun as a dependency of a new
    run: the same scores, another timing or code version) and the rest is archived.
    """
    results, archive = Path(results), Path(archive)
    if not results.is_dir():
        raise G2AError("results folder not found", path=results,
                       fix="run the workflow first, or name the folder that holds one folder per data set")
    planned = _planned(results, archive / "results")
    # each destination read once: None where nothing is archived yet, else whether it holds the same bytes
    same = {dest: (dest.read_bytes() == data) if dest.exists() else None for _, dest, data in planned}
    conflict = next(((source, dest) for source, dest, _ in planned if same[dest] is False), None)
    if conflict and not keep_archived:
        source, dest = conflict
        raise G2AError(f"already archived with other contents than {source}", path=dest,
                       fix="archive this run into another folder, pass --keep-archived to keep the archived "
                           "version (a job rerun as a dependency), or delete the archived file if it is wrong")
    summary = ArchiveSummary()
    for _, dest, data in planned:
        if same[dest] is None:
            with atomic_path(dest) as tmp:
                tmp.write_bytes(data)
        {None: summary.copied, True: summary.unchanged, False: summary.kept_archived}[same[dest]].append(
            dest.relative_to(archive))
    return summary
