"""What the benchmarks that drive the `g2a` command line share: the command and a runner that times it."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
G2A = [str(Path(sys.executable).with_name("g2a"))]  # the g2a of the interpreter that runs the benchmark


def run(cmd: list[object], cwd: Path = REPO) -> None:
    """Run a CLI command in `cwd` (default: the repository root), echoing it and its wall time."""
    t0 = time.perf_counter()
    print("$", " ".join(str(c) for c in cmd)[:300], flush=True)
    subprocess.run([str(c) for c in cmd], check=True, cwd=cwd)
    print(f"  ({time.perf_counter() - t0:.0f} s)", flush=True)
