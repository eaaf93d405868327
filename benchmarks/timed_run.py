"""Run Snakemake targets in one go and write the wall time it took, beside the sum of its jobs' times.

job_times.py adds up the benchmark files of jobs that may have run on different days; this runs the target
from where results/ stands now, one invocation of `snakemake --profile profiles/default`, and times it
start to end, scheduling and Snakemake's own start included. Only a run that ends with every job done is
written; a failed or interrupted one prints why and writes nothing.

Example (one seed's main table at the default, from an empty results/):
  python benchmarks/timed_run.py results/synth/paper/main_table.csv --markdown docs/default/one_seed_wall.md \\
      -- --configfile config/one_seed.yaml
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from datetime import UTC, datetime
from pathlib import Path

from g2a.device import cpu_model

SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("targets", nargs="+", help="Snakemake targets; after `--`, Snakemake's own options")
    parser.add_argument("--workdir", type=Path, default=Path("."), help="checkout holding results/")
    parser.add_argument("--markdown", type=Path, help="also write the table here (e.g. for a README include block)")
    args, rest = parser.parse_known_args()
    args.snakemake_args = [a for a in rest if a != "--"]
    return args


def jobs_to_run(dry_run_output: str) -> int:
    """How many jobs a Snakemake dry run plans: its job-stats table's `total` row (0 when nothing is to do)."""
    found = re.findall(r"^total\s+(\d+)\s*$", dry_run_output, flags=re.MULTILINE)
    return int(found[-1]) if found else 0


def wall_table(targets: list[str], snakemake_args: list[str], jobs: int, start: datetime, seconds: float,
               cpu: str) -> list[str]:
    """Markdown lines: what ran, on what, when, and how long."""
    command = " ".join(["snakemake --profile profiles/default", *targets, *snakemake_args])
    end = datetime.fromtimestamp(start.timestamp() + seconds, tz=UTC)
    return [
        "| command | jobs | cpu | start (UTC) | end (UTC) | wall min |",
        "|---|---|---|---|---|---|",
        f"| `{command}` | {jobs} | {cpu} | {start:%Y-%m-%d %H:%M} | {end:%Y-%m-%d %H:%M} | {seconds / 60:.1f} |",
    ]


def main() -> None:
    args = parse_args()
    base = [SNAKEMAKE, "--profile", "profiles/default", *args.targets, *args.snakemake_args]
    dry = subprocess.run([*base, "-n"], cwd=args.workdir, capture_output=True, text=True)
    if dry.returncode != 0:
        sys.exit(f"{' '.join(base)} -n failed in {args.workdir}:\n{dry.stdout[-2000:]}{dry.stderr[-2000:]}")
    jobs = jobs_to_run(dry.stdout + dry.stderr)
    if jobs == 0:
        sys.exit(f"nothing to run for {' '.join(args.targets)} in {args.workdir}: its outputs are up to date, so "
                 "there is nothing to time; run it where results/ lacks them (a fresh checkout)")
    start, began = datetime.now(UTC), time.monotonic()
    done = subprocess.run(base, cwd=args.workdir)
    seconds = time.monotonic() - began
    if done.returncode != 0:
        sys.exit(f"snakemake exited {done.returncode} after {seconds / 60:.1f} min: not a finished run, nothing "
                 "written; rerun this command after fixing the failed job (finished jobs are kept)")
    lines = wall_table(args.targets, args.snakemake_args, jobs, start, seconds, cpu_model())
    print("\n".join(lines))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
