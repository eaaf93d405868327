"""What a Snakemake target costs, from the benchmark files its jobs wrote: the sum of the wall times of every
job of the target (as `snakemake -n --forceall TARGET` lists them), grouped by run (seed, variant, ablation,
adaptability baselines, tables) and by kind of job (training, pseudo-labelling, evaluation, the rest).

The sum is what the target would take run in one go with one job at a time, from jobs that may have run on
different days; a job never run shows up as missing, not as zero. A training job that was killed and
resumed wrote its benchmark file in its last attempt only: the training time of its earlier attempts, each
up to its last saved state, is read from its curve (`earlier_attempts_seconds`, g2a.train.curve) and added,
here and to the measured times that --estimate takes its medians from. What an attempt did after its last
saved state, and its start-up, is lost work and not counted. Run it in the checkout that holds results/, or
name with --results-in a folder holding another results/ (an archive of `g2a archive`).

With --estimate, each job not run yet is given the median time of the same job measured elsewhere in the
folder: first the same job of another seed (seed 1's no_mixview train_5 for seed 2's), then any job of its
name (another chain's train_5, another maximum height's train_classmix), then its class (a baseline's training,
any evaluation): what the rest of a target would take on the machine that measured them, printed apart from
the measured sum.

Example (the whole paper target, three seeds, as config/config.yaml):
  python benchmarks/job_times.py results/synth/paper/index.md
  python benchmarks/job_times.py results/synth/paper/index.md --estimate
  python benchmarks/job_times.py results/synth/paper/main_table.csv -- --configfile config/one_seed.yaml
  python benchmarks/job_times.py results/synth/paper/index.md --markdown results/synth/benchmarks/paper_times.md
"""

from __future__ import annotations

import argparse
import csv
import re
import statistics
import subprocess
import sys
from collections import defaultdict
from collections.abc import Mapping
from pathlib import Path

from g2a.train.curve import earlier_attempts_seconds

SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))
KINDS = ("train", "pseudolabel", "eval", "other")


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("targets", nargs="+", help="Snakemake targets; after `--`, Snakemake's own options")
    parser.add_argument("--workdir", type=Path, default=Path("."), help="checkout holding results/")
    parser.add_argument("--results-in", type=Path,
                        help="folder holding the results/ whose benchmark files are read (default: the workdir; "
                             "e.g. an archive written by `g2a archive`)")
    parser.add_argument("--markdown", type=Path, help="also write the table here (e.g. for a README include block)")
    parser.add_argument("--estimate", action="store_true",
                        help="estimate each job not run yet from the same jobs measured in the folder")
    args, rest = parser.parse_known_args()
    args.snakemake_args = [a for a in rest if a != "--"]
    return args


def target_jobs(targets: list[str], snakemake_args: list[str], workdir: Path) -> dict[Path, Path | None]:
    """The benchmark file of every job that the targets need, run or not (a forced dry run), each with its
    training curve (None for a job that trains nothing)."""
    cmd = [SNAKEMAKE, "-n", "--forceall", *targets, *snakemake_args]
    done = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{' '.join(cmd)} failed in {workdir}:\n{done.stdout[-2000:]}{done.stderr[-2000:]}")
    return jobs_in_dry_run(done.stdout + done.stderr)


def jobs_in_dry_run(text: str) -> dict[Path, Path | None]:
    """{benchmark: curve or None} of every job block (`rule NAME:` to the next, indented in a group job) of a
    dry run's output."""
    jobs: dict[Path, Path | None] = {}
    for block in re.split(r"^\s*(?:local)?(?:rule|checkpoint) \S+:$", text, flags=re.MULTILINE)[1:]:
        benchmarks = re.findall(r"^\s*benchmark: (\S+)$", block, flags=re.MULTILINE)
        if len(benchmarks) > 1:
            sys.exit(f"a job block of the dry run names {len(benchmarks)} benchmark files ({', '.join(benchmarks)}): "
                     "job_times.py cannot tell the jobs apart; report this with the Snakemake version")
        if not benchmarks:
            continue
        outputs = re.search(r"^\s*output: (.+)$", block, flags=re.MULTILINE)
        curves = [p for p in (outputs.group(1).split(", ") if outputs else []) if p.endswith(".curve.csv")]
        jobs[Path(benchmarks[0])] = Path(curves[0]) if curves else None
    return dict(sorted(jobs.items()))


def job_seconds(tsv: Path) -> float:
    """The job's wall time in seconds (the mean over Snakemake's repeats, if any)."""
    with tsv.open(newline="") as handle:
        rows = list(csv.DictReader(handle, delimiter="\t"))
    if not rows:
        raise ValueError(f"{tsv}: no rows; delete it and rerun the job")
    return statistics.fmean(float(row["s"]) for row in rows)


def earlier_seconds(root: Path, benchmark: Path, curves: Mapping[Path, Path | None]) -> float:
    """The training time of a resumed job's attempts before the one its benchmark timed, from its curve."""
    curve = curves.get(benchmark)
    return earlier_attempts_seconds(root / curve) if curve and (root / curve).is_file() else 0.0


def group_of(benchmark: Path) -> tuple[str, str]:
    """(run, kind) of a job: its run from the path below benchmarks/, its kind from the file name."""
    parts = benchmark.parts
    below = parts[parts.index("benchmarks") + 1:-1]
    if below[:1] in (("seeds",), ("variants",), ("ablations",)) and len(below) >= 2:
        run = "/".join(below[:2])
    elif below[:1] == ("baselines",) and len(below) >= 2:
        run = "adaptability (" + below[1] + ")"
    elif below[:1] == ("paper",):
        run = "tables and figures"
    else:
        run = "train.seed (chain, baselines, data)"
    stem = benchmark.stem
    kind = next((k for k in KINDS[:-1] if stem.startswith(k)), "other")
    return run, kind


def job_class(stem: str) -> str:
    """What a job not measured itself may be estimated from: a chain's stage job only from the same stage
    (N_1 trains longer), a baseline's training from any baseline's, any evaluation from any evaluation."""
    if re.fullmatch(r"(train|pseudolabel)_\d+", stem):
        return stem
    if stem.startswith("train_"):
        return "train (baseline)"
    if stem.startswith("eval_"):
        return "eval"
    return re.sub(r"X\d+", "X", stem)  # pseudolabel_X<k>_by_N1: one height's labels by N_1


def job_key(benchmark: Path) -> str:
    """A job as it is in every seed: its path below benchmarks/ without the seed folder (seeds/<s>/), so that
    seed 2's no_mixview train_5 is estimated from another seed's no_mixview train_5 before any train_5."""
    parts = list(benchmark.parts[benchmark.parts.index("benchmarks") + 1:])
    seeded = "seeds" in parts[:-1]
    while "seeds" in parts[:-1]:
        at = parts.index("seeds")
        del parts[at:at + 2]
    if seeded and len(parts) == 1 and re.fullmatch(r"(train|pseudolabel)_\d+\.tsv", parts[0]):
        parts.insert(0, "ours")  # the main chain's stages: seeds/<s>/train_5 is the train seed's ours/train_5
    return "/".join(parts)[: -len(".tsv")]


Medians = tuple[dict[str, float], dict[str, float], dict[str, float]]


def measured_medians(root: Path, dataset: str, curves: Mapping[Path, Path | None]) -> Medians:
    """Median seconds of every job measured under root/results/<dataset>/benchmarks/ (a resumed job of the
    target with its earlier attempts): by job (`job_key`), by file stem and by class."""
    found: tuple[dict[str, list[float]], ...] = (defaultdict(list), defaultdict(list), defaultdict(list))
    for tsv in (root / "results" / dataset / "benchmarks").rglob("*.tsv"):
        seconds = job_seconds(tsv) + earlier_seconds(root, tsv.relative_to(root), curves)
        for table, key in zip(found, (job_key(tsv), tsv.stem, job_class(tsv.stem)), strict=True):
            table[key].append(seconds)
    by_key, by_stem, by_class = ({k: statistics.median(v) for k, v in table.items()} for table in found)
    return by_key, by_stem, by_class


def time_table(benchmarks: list[Path], root: Path, estimate: bool = False,
               curves: Mapping[Path, Path | None] | None = None) -> list[str]:
    """Markdown lines: jobs, missing jobs and minutes of each kind per run, a total row and a summary line
    (with `estimate`, a column and a line for the missing jobs' estimated minutes).

    `curves`: a training job's curve, for the earlier attempts of a resumed job (`earlier_attempts_seconds`).
    """
    seconds: dict[str, dict[str, float]] = {}
    jobs: dict[str, int] = defaultdict(int)
    missing: dict[str, int] = defaultdict(int)
    estimated: dict[str, float] = defaultdict(float)
    medians: dict[str, Medians] = {}
    unknown, resumed, resumed_seconds = 0, 0, 0.0
    curves = curves or {}
    for benchmark in benchmarks:
        run, kind = group_of(benchmark)
        seconds.setdefault(run, dict.fromkeys(KINDS, 0.0))
        jobs[run] += 1
        path = root / benchmark
        if path.is_file():
            earlier = earlier_seconds(root, benchmark, curves)
            seconds[run][kind] += job_seconds(path) + earlier
            resumed, resumed_seconds = resumed + (earlier > 0), resumed_seconds + earlier
            continue
        missing[run] += 1
        if estimate:
            dataset = benchmark.parts[benchmark.parts.index("benchmarks") - 1]
            if dataset not in medians:
                medians[dataset] = measured_medians(root, dataset, curves)
            by_key, by_stem, by_class = medians[dataset]
            guess = by_key.get(job_key(benchmark), by_stem.get(benchmark.stem, by_class.get(job_class(benchmark.stem))))
            if guess is None:
                unknown += 1
            estimated[run] += guess or 0.0
    header = ["run", "jobs", "missing", *(f"{k} min" for k in KINDS), "total min"]
    header += ["missing, estimated min"] if estimate else []
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    totals = dict.fromkeys(KINDS, 0.0)
    for run in sorted(seconds):
        for kind in KINDS:
            totals[kind] += seconds[run][kind]
        cells = [f"{seconds[run][k] / 60:.1f}" for k in KINDS]
        extra = f" {estimated[run] / 60:.1f} |" if estimate else ""
        lines.append(f"| {run} | {jobs[run]} | {missing[run]} | " + " | ".join(cells)
                     + f" | {sum(seconds[run].values()) / 60:.1f} |" + extra)
    cells = [f"{totals[k] / 60:.1f}" for k in KINDS]
    extra = f" {sum(estimated.values()) / 60:.1f} |" if estimate else ""
    lines.append(f"| all | {sum(jobs.values())} | {sum(missing.values())} | " + " | ".join(cells)
                 + f" | {sum(totals.values()) / 60:.1f} |" + extra)
    total = sum(totals.values())
    lines += ["", f"{sum(jobs.values())} jobs, {sum(missing.values())} not run yet; "
                  f"measured jobs add up to {total / 3600:.2f} h ({total:.0f} s)"
                  + (f", {resumed_seconds:.0f} s of it earlier attempts of {resumed} resumed jobs" if resumed else "")]
    if estimate:
        rest = sum(estimated.values())
        lines[-1] += (f"; the jobs not run yet, estimated from the same jobs measured here, "
                      f"{rest / 3600:.2f} h ({rest:.0f} s), in all {(total + rest) / 3600:.2f} h"
                      + (f" (left out, with nothing like them measured: {unknown} jobs)" if unknown else ""))
    return lines


def main() -> None:
    args = parse_args()
    jobs = target_jobs(args.targets, args.snakemake_args, args.workdir)
    lines = time_table(list(jobs), args.results_in or args.workdir, args.estimate, jobs)
    print("\n".join(lines))
    if args.markdown:
        args.markdown.parent.mkdir(parents=True, exist_ok=True)
        args.markdown.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
