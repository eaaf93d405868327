"""The paper's claims (Sec. V), checked on the measured evaluations: one row per claim with what was
measured, the paper's number where it states one, and whether the claim holds here.

The claims are the ones the reproduction checks (README, "Reproducing the paper's experiments"):
1. Ground-only falls steadily with height; 2. Ours beats Ground-only at every height from `from_height` up,
with at least the paper's mean RAI and RAI at the top height; 3. Ours beats Pseudo-Labeling and ClassMix
(and whether those two fall below Ground-only, as in the paper); 4. denser sampling, MixView and
nearest-neighbour pseudo-labelling each help; 5. the Oracle bounds every method, and the share of the
Ground-only-to-Oracle gap that Ours closes. Every variant of ours beyond the paper gets a row: kept if it
beats Ours by more than Ours' spread over the seeds. The numbers come from the same eval CSVs and the same
RAI (g2a.metrics.rai) as the tables.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from g2a.errors import ConfigError
from g2a.metrics import rai
from g2a.paper import Row, Runs, Scores, gap_closed, main_table_of, read_runs
from g2a.report import NO_VALUE

GROUND_ONLY, OURS, ORACLE = "Ground-only", "Ours", "Oracle"
PSEUDO_LABELING, CLASSMIX = "Pseudo-Labeling", "ClassMix"


@dataclass(frozen=True)
class PaperNumbers:
    """What the paper reports (AirSim-Drone, Table 3, by default) and the height its claim 2 starts at."""

    ground_only_drop: float = -0.457  # Ground-only's relative change from the lowest to the top flight height
    rai_mean: float = 0.208  # Ours against Ground-only, of the means over heights
    rai_top: float = 0.477  # Ours against Ground-only at the top flight height
    from_height: float = 3.0  # Ours above Ground-only at every height from here up
    pseudo_labeling_rai: float = -0.079  # Pseudo-Labeling against Ground-only, of the means (0.457 / 0.496)
    classmix_rai: float = -0.629  # ClassMix against Ground-only, of the means (0.184 / 0.496)


def _per_height(scores: Scores) -> dict[float, float]:
    """Flight height -> mean over seeds of the mIoU there."""
    return {scores.heights[k]: float(v) for k, v in zip(scores.flight, scores.height_means(), strict=True)}


def _mean(curve: Mapping[float, float]) -> float:
    return float(np.mean(list(curve.values())))


def _yes(holds: bool, *numbers: float) -> str:
    """The verdict; none (a dash) where a number it rests on is undefined (an RAI against a score of 0)."""
    if any(np.isnan(n) for n in numbers):
        return NO_VALUE
    return "yes" if holds else "no"


def _pct(value: float) -> str:
    """A relative change as a signed percentage; a dash where it is undefined (NaN)."""
    return NO_VALUE if np.isnan(value) else f"{value:+.1%}"


def _row(claim: str, measured: str, paper: str, holds: str) -> Row:
    return {"claim": claim, "measured": measured, "paper": paper, "holds": holds}


def _ground_only_falls(go: Mapping[float, float], paper: PaperNumbers) -> Row:
    heights = sorted(go)
    steps = [rai(go[b], go[a]) for a, b in zip(heights, heights[1:], strict=False)]
    drop = rai(go[heights[-1]], go[heights[0]])
    measured = f"{_pct(drop)} from {heights[0]:g} to {heights[-1]:g} m; "
    if steps:
        measured += f"{sum(s < 0 for s in steps)} of {len(steps)} steps down, the largest {_pct(min(steps))}"
    else:
        measured += "one flight height: no steps"
    holds = _yes(all(s < 0 for s in steps), *steps) if steps else NO_VALUE
    return _row(f"1. Ground-only falls steadily with height ({heights[0]:g} to {heights[-1]:g} m)", measured,
                _pct(paper.ground_only_drop), holds)


def _ours_above_ground_only(ours: Mapping[float, float], go: Mapping[float, float], table: Mapping[str, Row],
                            paper: PaperNumbers) -> list[Row]:
    top = max(go)
    upper = [h for h in sorted(go) if h >= paper.from_height]
    below = [h for h in upper if ours[h] <= go[h]]
    lower = [h for h in sorted(go) if h < paper.from_height and ours[h] <= go[h]]
    parts = [f"above at {len(upper) - len(below)} of {len(upper)} heights from {paper.from_height:g} m up"]
    parts += [f"not at {h:g} m ({_pct(rai(ours[h], go[h]))})" for h in below]
    parts += [f"under {paper.from_height:g} m, not at {h:g} m ({_pct(rai(ours[h], go[h]))})" for h in lower]
    rai_mean, rai_top = float(table[OURS]["rai_mean"]), float(table[OURS]["rai_top"])  # type: ignore[arg-type]
    return [
        _row(f"2. Ours above Ground-only at every height from {paper.from_height:g} m up", "; ".join(parts),
             "every height", _yes(not below)),
        _row("2. mean RAI of Ours against Ground-only at least the paper's", _pct(rai_mean),
             _pct(paper.rai_mean), _yes(rai_mean >= paper.rai_mean, rai_mean)),
        _row(f"2. RAI of Ours at the top height ({top:g} m) at least the paper's", _pct(rai_top),
             _pct(paper.rai_top), _yes(rai_top >= paper.rai_top, rai_top)),
    ]


def _ours_above_baselines(curves: Mapping[str, Mapping[float, float]], paper: PaperNumbers) -> list[Row]:
    ours, go = _mean(curves[OURS]), _mean(curves[GROUND_ONLY])
    rows = []
    for baseline, paper_rai in ((PSEUDO_LABELING, paper.pseudo_labeling_rai), (CLASSMIX, paper.classmix_rai)):
        if baseline not in curves:
            continue
        other = _mean(curves[baseline])
        rows.append(_row(f"3. Ours above {baseline} on the mean over heights", f"{ours:.3f} against {other:.3f}",
                         "yes", _yes(ours > other)))
        below = paper_rai < 0  # the paper's verdict: below Ground-only, or not (AIRs-Street's Pseudo-Labeling: level)
        rows.append(_row(f"3. {baseline} {'below' if below else 'not below'} Ground-only on the mean, as in the paper",
                         f"{other:.3f} against {go:.3f} ({_pct(rai(other, go))})", _pct(paper_rai),
                         _yes((other < go) == below)))
    return rows


def _oracle_bounds(curves: Mapping[str, Mapping[float, float]], table: Sequence[Row]) -> list[Row]:
    oracle = curves[ORACLE]
    beaten = [f"{name} at {h:g} m" for name, curve in curves.items() if name != ORACLE
              for h in sorted(curve) if curve[h] > oracle[h]]
    closed = gap_closed(table, OURS, GROUND_ONLY, ORACLE)
    return [
        _row("5. the Oracle bounds every method at every height",
             "at every height" if not beaten else "not: " + ", ".join(beaten), "yes", _yes(not beaten)),
        _row("5. share of the Ground-only to Oracle gap that Ours closes", f"{closed:.1%}", NO_VALUE, NO_VALUE),
    ]


def _variants(curves: Mapping[str, Mapping[float, float]], table: Mapping[str, Row]) -> list[Row]:
    """A row per variant of ours: kept if its mean beats Ours' by more than Ours' spread over the seeds (the
    sample std of its per-seed means); with one seed there is no spread, and the row says so."""
    ours = _mean(curves[OURS])
    spread = float(table[OURS]["mean_seed_std"])  # type: ignore[arg-type]
    rows = []
    for name, curve in curves.items():
        if not name.startswith(f"{OURS} + "):
            continue
        lead = _mean(curve) - ours
        measured = f"{_mean(curve):.3f} against {ours:.3f} ({_pct(rai(_mean(curve), ours))})"
        if np.isnan(spread):
            measured += "; one seed: no spread to judge by"
            holds = NO_VALUE
        else:
            measured += f"; Ours' spread over {table[OURS]['seeds']} seeds {spread:.3f}"
            holds = _yes(lead > spread)
        rows.append(_row(f"beyond the paper: {name} above Ours on the mean by more than Ours' spread over seeds "
                         "(kept if so)", measured, NO_VALUE, holds))
    return rows


def _ablations(curves: Mapping[str, Mapping[float, float]], sampling: Mapping[int, str],
               without: Mapping[str, str], against: Mapping[str, str]) -> list[Row]:
    rows = []
    if len(sampling) >= 2:
        intervals = sorted(sampling)
        means = [_mean(curves[sampling[k]]) for k in intervals]
        rows.append(_row(f"4. denser sampling helps ({' ≥ '.join(f'{k} m' for k in intervals)} intervals)",
                         " ≥ ".join(f"{m:.3f}" for m in means), "yes",
                         _yes(all(a >= b for a, b in zip(means, means[1:], strict=False)))))
    for part, name in without.items():
        base = against.get(name, OURS)
        with_part, other = _mean(curves[base]), _mean(curves[name])
        measured = (f"{with_part:.3f} with{'' if base == OURS else f' ({base})'}, {other:.3f} without "
                    f"({name}; {_pct(rai(with_part, other))})")
        rows.append(_row(f"4. {part} helps", measured, "yes", _yes(with_part > other)))
    return rows


def claims_table(main: Sequence[Runs], ablations: Sequence[Runs] = (), sampling: Mapping[int, str] | None = None,
                 without: Mapping[str, str] | None = None, paper: PaperNumbers | None = None,
                 against: Mapping[str, str] | None = None) -> list[Row]:
    """Each of the paper's claims on these runs (main: the main table's; ablations: the ablation table's).

    `sampling` maps a sampling interval to its ablation run (1 is the method's own, "Ours"); `without` maps
    a part of the method (e.g. "MixView") to the ablation run that drops it, compared with Ours unless
    `against` maps that run to another ablation run (the same changes with the part kept). Claims whose runs
    are missing (no Oracle, no ablations) have no row.
    """
    paper = paper or PaperNumbers()
    scores = read_runs(main)
    for name in (GROUND_ONLY, OURS):
        if name not in scores:
            raise ConfigError(f"the claims need a run named {name!r} among the main table's runs",
                              fix="name the runs with --run as `g2a paper main` does")
    curves = {name: _per_height(s) for name, s in scores.items()}
    table = main_table_of(scores, GROUND_ONLY)  # the RAIs and the gap closed exactly as the main table has them
    rows = [_ground_only_falls(curves[GROUND_ONLY], paper)]
    rows += _ours_above_ground_only(curves[OURS], curves[GROUND_ONLY], {str(r["method"]): r for r in table}, paper)
    rows += _ours_above_baselines(curves, paper)
    ablation_curves = {name: _per_height(s) for name, s in read_runs(ablations).items()}
    named = {*(sampling or {}).values(), *(without or {}).values(), *(against or {}).values()}
    needed = named | {OURS} if named else set()  # claim 4 compares each ablation with the same seed's Ours
    missing = sorted(needed - set(ablation_curves))
    if missing:
        raise ConfigError(f"the claims name ablation runs {', '.join(missing)} that are not among the ablations",
                          fix="give each with --ablation NAME=CSV, as `g2a paper ablations` does")
    if ablation_curves:
        rows += _ablations(ablation_curves, sampling or {}, without or {}, against or {})
    if ORACLE in curves:
        rows += _oracle_bounds(curves, table)
    rows += _variants(curves, {str(r["method"]): r for r in table})
    return rows
