"""Run Snakemake targets in one go and write the wall time it took, beside the sum of its jobs' times.

job_times.py adds up the benchmark files of jobs that may have run on different days; this runs the target
from where results/ stands now, one invocation of `snakemake --profile profiles/default`, and times it
start to end, scheduling and Snakemake's own start included. Only a run that ends with every job done
writes its table; a failed or interrupted one prints why and writes none.

With --segments FILE a run may be killed and resumed (the same command again): each invocation adds a
segment to FILE (start, end, seconds, jobs planned, outcome, CPU, command) and keeps its end current every
30 s, so that a segment killed with its machine or session keeps its time to within 30 s. When a run ends
with every job done, its wall time is the sum of its segments (the time between them not counted) and the
table says how many there were, and on which CPUs. A file of another command is refused.

Example (one seed's main table at the default, from an empty results/):
  python benchmarks/timed_run.py results/synth/paper/main_table.csv --markdown docs/default/one_seed_wall.md \\
      -- --configfile config/one_seed.yaml
  python benchmarks/timed_run.py results/synth/paper/index.md --segments results/paper_wall.tsv \\
      --markdown results/paper_wall.md    # again after a kill, until it ends
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path

from g2a.device import cpu_model
from g2a.io import atomic_path

SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
SEGMENT_FIELDS = ("start", "end", "seconds", "jobs", "outcome", "cpu", "command")
HEARTBEAT_S = 30.0


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("targets", nargs="+", help="Snakemake targets; after `--`, Snakemake's own options")
    parser.add_argument("--workdir", type=Path, default=Path("."), help="checkout holding results/")
    parser.add_argument("--markdown", type=Path, help="also write the table here (e.g. for a README include block)")
    parser.add_argument("--segments", type=Path,
                        help="TSV of this run's segments: time a run that is killed and resumed (see above)")
    args, rest = parser.parse_known_args()
    args.snakemake_args = [a for a in rest if a != "--"]
    return args


def jobs_to_run(dry_run_output: str) -> int:
    """How many jobs a Snakemake dry run plans: its job-stats table's `total` row (0 when nothing is to do)."""
    found = re.findall(r"^total\s+(\d+)\s*$", dry_run_output, flags=re.MULTILINE)
    return int(found[-1]) if found else 0


def display_command(targets: list[str], snakemake_args: list[str]) -> str:
    """The Snakemake command line as the table shows it."""
    return " ".join(["snakemake --profile profiles/default", *targets, *snakemake_args])


def wall_table(targets: list[str], snakemake_args: list[str], segments: list[Segment]) -> list[str]:
    """Markdown lines: what ran, on what, when, and how long: the jobs planned at the first segment's start,
    the first start and last end, every segment's CPU, their seconds summed, and a line on how many there were
    (a run in one go is one segment)."""
    first, last = segments[0], segments[-1]
    cpu = " + ".join(dict.fromkeys(s.cpu for s in segments))
    seconds = sum(s.seconds for s in segments)
    lines = [
        "| command | jobs | cpu | start (UTC) | end (UTC) | wall min |",
        "|---|---|---|---|---|---|",
        f"| `{display_command(targets, snakemake_args)}` | {first.jobs} | {cpu} | {first.start:%Y-%m-%d %H:%M} "
        f"| {last.end:%Y-%m-%d %H:%M} | {seconds / 60:.1f} |",
    ]
    if len(segments) > 1:
        killed = sum(s.outcome != "done" for s in segments[:-1])
        lines += ["", f"In {len(segments)} segments ({killed} killed or failed and resumed): wall min is their sum, "
                      "the time between them not counted; "
                      + "; ".join(f"{s.start:%Y-%m-%d %H:%M}–{s.end:%H:%M} {s.seconds / 60:.1f} min, {s.jobs} jobs "
                                  f"planned, {s.outcome}" for s in segments)]
    return lines


@dataclass
class Segment:
    """One invocation of a run that may be killed and resumed."""

    start: datetime
    seconds: float
    jobs: int  # planned at its start
    outcome: str  # running (while it runs, or killed without a word), killed, failed, done
    cpu: str
    command: str  # display_command and the folder it ran in

    @property
    def end(self) -> datetime:
        return self.start + timedelta(seconds=self.seconds)


def read_segments(path: Path) -> list[Segment]:
    """The segments in `path` (none if it does not exist)."""
    if not path.is_file():
        return []
    with path.open(newline="") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    try:
        return [Segment(datetime.fromisoformat(r["start"]), float(r["seconds"]), int(r["jobs"]), r["outcome"],
                        r["cpu"], r["command"]) for r in rows]
    except (KeyError, TypeError, ValueError) as error:
        sys.exit(f"{path}: not a segments file of timed_run.py ({error}); give the file its --segments wrote")


def write_segments(path: Path, segments: list[Segment]) -> None:
    """Write `path` whole, atomically (a kill or a crash mid-write leaves the previous version)."""
    with atomic_path(path) as tmp, tmp.open("w", newline="") as handle:
        writer = csv.writer(handle, delimiter="\t", lineterminator="\n")
        writer.writerow(SEGMENT_FIELDS)
        for s in segments:
            writer.writerow([s.start.isoformat(timespec="seconds"), s.end.isoformat(timespec="seconds"),
                             f"{s.seconds:.1f}", s.jobs, s.outcome, s.cpu, s.command])


def earlier_segments(path: Path, command: str) -> list[Segment]:
    """The segments of this run so far; a segment left `running` was killed. Refuses a finished run's file and
    another command's."""
    segments = read_segments(path)
    if segments and segments[-1].outcome == "done":
        sys.exit(f"{path} holds a run that ended with every job done; name another file with --segments, or "
                 "delete it to time a new run")
    other = next((s.command for s in segments if s.command != command), None)
    if other is not None:
        sys.exit(f"{path} holds segments of another run ({other}), not of {command}; name another file with "
                 "--segments")
    return [dataclasses.replace(s, outcome="killed" if s.outcome == "running" else s.outcome) for s in segments]


def timed_segment(path: Path, jobs: int, command: str, cpu: str, run: Callable[[], int],
                  heartbeat_s: float = HEARTBEAT_S) -> tuple[int, list[Segment]]:
    """Run one segment, recorded in `path` and its end kept current every `heartbeat_s`: (return code of
    `run`, every segment of the run)."""
    segments = earlier_segments(path, command)
    current = Segment(datetime.now(UTC), 0.0, jobs, "running", cpu, command)
    segments.append(current)
    began, stop, lock = time.monotonic(), threading.Event(), threading.Lock()

    def record(outcome: str = "running") -> None:
        with lock:
            current.seconds, current.outcome = time.monotonic() - began, outcome
            write_segments(path, segments)

    def heartbeat() -> None:
        while not stop.wait(heartbeat_s):
            record()

    record()
    beat = threading.Thread(target=heartbeat, daemon=True)
    beat.start()
    code = None
    try:
        code = run()
    finally:
        stop.set()
        beat.join()
        record("killed" if code is None else "done" if code == 0 else "failed")  # None: interrupted (Ctrl-C)
    return code, segments


def main() -> None:
    args = parse_args()
    base = [SNAKEMAKE, "--profile", "profiles/default", *args.targets, *args.snakemake_args]
    dry = subprocess.run([*base, "-n"], cwd=args.workdir, capture_output=True, text=True)
    if dry.returncode != 0:
        sys.exit(f"{' '.join(base)} -n failed in {args.workdir}:\n{dry.stdout[-2000:]}{dry.stderr[-2000:]}")
    jobs = jobs_to_run(dry.stdout + dry.stderr)
    command = f"{display_command(args.targets, args.snakemake_args)} (in {args.workdir.resolve()})"
    resuming = bool(args.segments) and bool(earlier_segments(args.segments, command))
    if jobs == 0 and not resuming:  # a resumed run whose last segment was killed after its last job ends here
        sys.exit(f"nothing to run for {' '.join(args.targets)} in {args.workdir}: its outputs are up to date, so "
                 "there is nothing to time; run it where results/ lacks them (a fresh checkout)")
    def run() -> int:
        return subprocess.run(base, cwd=args.workdir).returncode

    if args.segments:
        code, segments = timed_segment(args.segments, jobs, command, cpu_model(), run)
    else:  # one go: a single segment, kept in memory
        start, began = datetime.now(UTC), time.monotonic()
        code = run()
        segments = [Segment(start, time.monotonic() - began, jobs, "done" if code == 0 else "failed", cpu_model(),
                            command)]
    if code != 0:
        sys.exit(f"snakemake exited {code} after {segments[-1].seconds / 60:.1f} min: not a finished run, "
                 "no table written; rerun this command after fixing the failed job (finished jobs are kept"
                 + (f", and {args.segments} counts this segment)" if args.segments else ")"))
    lines = wall_table(args.targets, args.snakemake_args, segments)
    print("\n".join(lines))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
