"""`g2a train` that every rank abandons right after its second resumable-state save (run under torchrun).

Used by tests/test_distributed.py to interrupt a DDP stage at a known iteration: rank 0 has written the
state, then all ranks exit with status 17, as a job killed at that point would leave it.
"""

from __future__ import annotations

import sys

from g2a.cli import main
from g2a.train import stage

_real_save = stage._save_resumable
_saves = {"n": 0}


def _save_then_exit(run, job, key) -> None:  # noqa: ANN001 (same signature as the patched function)
    _real_save(run, job, key)
    _saves["n"] += 1
    if _saves["n"] == 2:
        sys.exit(17)


stage._save_resumable = _save_then_exit

if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
