"""Whether two versions of g2a compute the same numbers: the tiny test chain (the working tree's
config/test.yaml, one thread a job, for both) run at a commit and at the working tree, each in a checkout of
its own with its own Snakefile and profile, and every eval CSV compared row by row.

A change that only moves code, renames or rewords (a refactor, an error message) must leave every score the
same to the last digit written; one that changes training, pseudo-labelling or evaluation shows here which
models and sequences moved. The provenance line (code version, input hashes) is left out of the comparison.

Example (what changed since the runs in docs/default/ were made):
  python benchmarks/same_results.py 94ba507
  python benchmarks/same_results.py 94ba507 --targets results/synth/eval_N4.csv results/synth/eval_oracle.csv
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
TARGETS = ("results/synth/eval_N1.csv", "results/synth/eval_N4.csv", "results/synth/eval_classmix.csv")


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("rev", help="the commit to compare the working tree with")
    parser.add_argument("--targets", nargs="+", default=list(TARGETS),
                        help="eval CSVs of the tiny test config to build and compare (default: %(default)s)")
    parser.add_argument("--keep", type=Path, help="keep both runs' folders here (default: a temporary folder)")
    parser.add_argument("--markdown", type=Path, help="also write the table here (e.g. for a README include block)")
    return parser.parse_args()


def checkout(rev: str | None, into: Path) -> Path:
    """A copy of the repository at `rev`, or of the working tree (tracked and untracked files) for None."""
    if rev is None:
        def left_out(folder: str, names: list[str]) -> list[str]:
            top = {".venv", ".git", "results", "data", "docs"} if Path(folder) == REPO else set()
            return [name for name in names if name in top or name == "__pycache__"]

        shutil.copytree(REPO, into, ignore=left_out)
    else:
        subprocess.run(["git", "clone", "-q", str(REPO), str(into)], check=True)
        subprocess.run(["git", "-C", str(into), "checkout", "-q", rev], check=True)
    return into


def tiny_config() -> dict:
    """The working tree's tiny test config (one thread a job), given to both versions alike."""
    sys.path.insert(0, str(REPO / "tests"))
    try:
        from workflow_helpers import base_config
    finally:
        sys.path.pop(0)
    return base_config()


def run_tiny_chain(code: Path, work: Path, targets: list[str], config: dict) -> None:
    """Build `targets` on `config` in `work` with the g2a, Snakefile and default profile of `code`."""
    import yaml

    work.mkdir(parents=True, exist_ok=True)
    (work / "test.yaml").write_text(yaml.safe_dump(config))
    bin_dir = Path(sys.executable).parent  # this environment's g2a and snakemake, importing the code of `code`
    env = {**os.environ, "PYTHONPATH": str(code), "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}"}
    command = [sys.executable, "-m", "snakemake", "-s", str(code / "Snakefile"), "--profile",
               str(code / "profiles" / "default"), *targets, "--configfile", str(work / "test.yaml")]
    done = subprocess.run(command, cwd=work, env=env, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"the tiny chain failed with the code of {code}:\n{done.stdout[-3000:]}{done.stderr[-3000:]}")


def compare(old: Path, new: Path, targets: list[str]) -> list[tuple[str, str, str]]:
    """(target, verdict, detail) per eval CSV: the same rows, or the first cell that differs."""
    from g2a.report import read_eval_csv  # rows without the provenance line

    verdicts = []
    for target in targets:
        a, b = read_eval_csv(old / target), read_eval_csv(new / target)
        if a == b:
            verdicts.append((target, "same", f"{len(a)} rows, every cell"))
            continue
        if len(a) != len(b) or (a and a[0].keys() != b[0].keys()):
            verdicts.append((target, "DIFFERS", f"{len(a)} rows of {list(a[0]) if a else []} against "
                                                f"{len(b)} of {list(b[0]) if b else []}"))
            continue
        row, column = next((i, c) for i, (x, y) in enumerate(zip(a, b, strict=True)) for c in x if x[c] != y[c])
        verdicts.append((target, "DIFFERS", f"row {row} ({a[row].get('sequence', '?')}), {column}: "
                                            f"{a[row][column]} against {b[row][column]}"))
    return verdicts


def main() -> int:
    args = parse_args()
    folder = args.keep or Path(tempfile.mkdtemp(prefix="g2a-same-results-"))
    try:
        versions = {"old": checkout(args.rev, folder / "code_old"), "new": checkout(None, folder / "code_new")}
        config = tiny_config()
        for name, code in versions.items():
            print(f"running the tiny chain with {'the working tree' if name == 'new' else args.rev} ...", flush=True)
            run_tiny_chain(code, folder / f"run_{name}", args.targets, config)
        verdicts = compare(folder / "run_old", folder / "run_new", args.targets)
    finally:
        if args.keep is None:
            shutil.rmtree(folder, ignore_errors=True)
    lines = [f"| eval CSV of the tiny chain | {args.rev} against the working tree | |", "|---|---|---|"]
    lines += [f"| `{target}` | {verdict} | {detail} |" for target, verdict, detail in verdicts]
    print("\n".join(lines))
    if args.markdown:
        args.markdown.write_text("\n".join(lines) + "\n")
    return 0 if all(verdict == "same" for _, verdict, _ in verdicts) else 1


if __name__ == "__main__":
    raise SystemExit(main())
