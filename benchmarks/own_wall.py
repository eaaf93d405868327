"""A run's own wall time: each segment of a segments file (benchmarks/timed_run.py --segments) less the union
of the pauses within it (benchmarks/paused.sh's log: the run stopped while tests or CI ran beside it).

Pauses may overlap (two at once) and straddle a segment's ends: each is clipped to the segment and the
overlapping ones merged, so no second is subtracted twice.

Example:
  python benchmarks/own_wall.py docs/default/epyc_dec20/paper_run_4c7c78b/paper_wall.tsv \\
      docs/default/epyc_dec20/paper_run_4c7c78b/pauses.log
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

from timed_run import read_segments

Interval = tuple[datetime, datetime]


@dataclass(frozen=True)
class SegmentWall:
    """One segment's seconds, its pauses (listed, and their union within it) and its own seconds."""

    start: datetime
    end: datetime
    pauses: int
    listed: float
    union: float

    @property
    def seconds(self) -> float:
        return (self.end - self.start).total_seconds()

    @property
    def own(self) -> float:
        return self.seconds - self.union


def read_pauses(path: Path) -> list[Interval]:
    """(start, end) in UTC of every line `DATE TIME DATE TIME N s paused: COMMAND` of a pause log."""
    pauses = []
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        words = line.split()
        if not words:
            continue
        try:
            start, end = (datetime.fromisoformat(f"{d}T{t}").replace(tzinfo=UTC) for d, t in (words[:2], words[2:4]))
        except (ValueError, IndexError):
            raise SystemExit(f"{path}: line {number} is not `DATE TIME DATE TIME N s paused: COMMAND`") from None
        pauses.append((start, end))
    return pauses


def merged(intervals: list[Interval]) -> list[Interval]:
    """The union of intervals as disjoint intervals, in order."""
    union: list[Interval] = []
    for start, end in sorted(intervals):
        if union and start <= union[-1][1]:
            union[-1] = (union[-1][0], max(union[-1][1], end))
        else:
            union.append((start, end))
    return union


def segments(segments_file: Path, pauses: list[Interval]) -> list[SegmentWall]:
    """Each segment of the file (read as timed_run.py writes it) with the pauses that fall in it, clipped to it."""
    if not segments_file.is_file():
        raise SystemExit(f"{segments_file}: no such segments file (timed_run.py --segments writes one)")
    out = []
    for segment in read_segments(segments_file):
        start, end = segment.start, segment.end
        inside = [(max(a, start), min(b, end)) for a, b in pauses if min(b, end) > max(a, start)]
        out.append(SegmentWall(start, end, len(inside), sum((b - a).total_seconds() for a, b in inside),
                               sum((b - a).total_seconds() for a, b in merged(inside))))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("segments", type=Path, help="the run's segments file (timed_run.py --segments)")
    parser.add_argument("pauses", type=Path, help="the pause log (benchmarks/paused.sh)")
    args = parser.parse_args()
    found = segments(args.segments, read_pauses(args.pauses))
    for seg in found:
        print(f"{seg.start:%F %T}..{seg.end:%F %T}: {seg.seconds:.0f} s, {seg.pauses} pauses ({seg.listed:.0f} s "
              f"listed, their union {seg.union:.0f} s), own {seg.own:.0f} s")
    own = sum(seg.own for seg in found)
    print(f"own wall time in all: {own:.0f} s = {own / 3600:.2f} h over {len(found)} segment(s)")


if __name__ == "__main__":
    main()
