"""The paper's claims (g2a.claims) on hand-made eval CSVs: each claim holds or fails on the numbers."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_paper import write_eval

from g2a.claims import PaperNumbers, claims_table
from g2a.errors import ConfigError
from g2a.paper import Runs

GO = {2: 0.50, 3: 0.45, 4: 0.40}


def runs(tmp_path: Path, **curves: dict[float, float]) -> list[Runs]:
    """One run per keyword (underscores become spaces and dashes as the method names need)."""
    names = {"ground_only": "Ground-only", "pseudo_labeling": "Pseudo-Labeling", "classmix": "ClassMix",
             "ours": "Ours", "oracle": "Oracle", "ours_ema": "Ours + ema_teacher"}
    return [Runs(names.get(key, key), (write_eval(tmp_path / f"{key}.csv", curve),)) for key, curve in curves.items()]


def by_claim(table: list[dict[str, object]]) -> dict[str, dict[str, object]]:
    return {str(row["claim"]): row for row in table}


def test_each_claim_of_the_main_table_holds_or_fails_on_its_numbers(tmp_path: Path) -> None:
    main = runs(tmp_path, ground_only=GO, pseudo_labeling={2: 0.5, 3: 0.45, 4: 0.41},
                classmix={2: 0.4, 3: 0.4, 4: 0.4}, ours={2: 0.48, 3: 0.5, 4: 0.6},
                ours_ema={2: 0.48, 3: 0.5, 4: 0.59}, oracle={2: 0.7, 3: 0.7, 4: 0.7})
    rows = by_claim(claims_table(main))
    falls = rows["1. Ground-only falls steadily with height (2 to 4 m)"]
    assert falls["holds"] == "yes" and "-20.0% from 2 to 4 m; 2 of 2 steps down, the largest -11.1%" in str(
        falls["measured"])
    above = rows["2. Ours above Ground-only at every height from 3 m up"]
    assert above["holds"] == "yes" and "under 3 m, not at 2 m (-4.0%)" in str(above["measured"])
    mean_rai = rows["2. mean RAI of Ours against Ground-only at least the paper's"]
    assert mean_rai["measured"] == "+17.0%" and mean_rai["paper"] == "+20.8%" and mean_rai["holds"] == "no"
    assert rows["2. RAI of Ours at the top height (4 m) at least the paper's"]["holds"] == "yes"  # +50 %
    assert rows["3. Ours above Pseudo-Labeling on the mean over heights"]["holds"] == "yes"
    pseudo_labeling = rows["3. Pseudo-Labeling below Ground-only on the mean, as in the paper"]
    assert pseudo_labeling["holds"] == "no" and pseudo_labeling["paper"] == "-7.9%"  # +0.7 % here
    classmix = rows["3. ClassMix below Ground-only on the mean, as in the paper"]
    assert classmix["holds"] == "yes" and classmix["paper"] == "-62.9%"
    assert rows["5. the Oracle bounds every method at every height"]["holds"] == "yes"
    closed = rows["5. share of the Ground-only to Oracle gap that Ours closes"]
    assert closed["measured"] == "30.7%"  # (0.5267 - 0.45) / (0.7 - 0.45), the main table's rounded means
    variant = rows[VARIANT.format("ema_teacher")]
    assert variant["holds"] == "—"
    assert variant["measured"] == "0.523 against 0.527 (-0.6%); one seed: no spread to judge by"
    assert not any(str(claim).startswith("4.") for claim in rows)  # no ablations given


def test_claims_on_one_flight_height_or_a_ground_only_of_zero_have_a_dash_not_a_verdict(tmp_path: Path) -> None:
    """No steps to fall by at one height, and no RAI against an mIoU of 0: those cells are a dash (one line per
    claim still), never a crash or a 'no' drawn from NaN."""
    rows = by_claim(claims_table(runs(tmp_path, ground_only={2: 0.5}, ours={2: 0.6})))
    falls = rows["1. Ground-only falls steadily with height (2 to 2 m)"]
    assert falls["measured"] == "+0.0% from 2 to 2 m; one flight height: no steps" and falls["holds"] == "—"
    rows = by_claim(claims_table(runs(tmp_path, ground_only={2: 0.0, 3: 0.0}, ours={2: 0.1, 3: 0.2})))
    assert rows["1. Ground-only falls steadily with height (2 to 3 m)"]["holds"] == "—"
    mean_rai = rows["2. mean RAI of Ours against Ground-only at least the paper's"]
    assert (mean_rai["measured"], mean_rai["holds"]) == ("—", "—")
    assert rows["2. RAI of Ours at the top height (3 m) at least the paper's"]["holds"] == "—"


VARIANT = "beyond the paper: Ours + {} above Ours on the mean by more than Ours' spread over seeds (kept if so)"


def test_a_variant_is_kept_only_if_it_leads_ours_by_more_than_ours_spread_over_seeds(tmp_path: Path) -> None:
    """Ours' per-seed means 0.50 and 0.52 (sample std 0.0141): a lead of 0.010 is within it, one of 0.020 not."""
    seeds = [{2: 0.5, 3: 0.5, 4: 0.5}, {2: 0.52, 3: 0.52, 4: 0.52}]

    def run(name: str, lead: float) -> Runs:
        return Runs(name, tuple(write_eval(tmp_path / f"{name}_{k}.csv", {h: v + lead for h, v in curve.items()})
                                for k, curve in enumerate(seeds)))

    main = [run("Ground-only", -0.1), run("Ours", 0.0), run("Ours + near", 0.01), run("Ours + far", 0.02)]
    rows = by_claim(claims_table(main))
    near, far = rows[VARIANT.format("near")], rows[VARIANT.format("far")]
    assert near["holds"] == "no" and near["measured"].endswith("Ours' spread over 2 seeds 0.014")
    assert far["holds"] == "yes"


def test_ours_below_the_baselines_or_the_papers_top_rai_fails_those_claims(tmp_path: Path) -> None:
    """The 'no' of claim 3's first rows and of claim 2's top-height RAI (+10 % here against the paper's +47.7 %)."""
    main = runs(tmp_path, ground_only=GO, pseudo_labeling={2: 0.6, 3: 0.6, 4: 0.6},
                classmix={2: 0.55, 3: 0.55, 4: 0.55}, ours={2: 0.51, 3: 0.46, 4: 0.44})
    rows = by_claim(claims_table(main))
    assert rows["3. Ours above Pseudo-Labeling on the mean over heights"]["holds"] == "no"
    assert rows["3. Ours above ClassMix on the mean over heights"] == {
        "claim": "3. Ours above ClassMix on the mean over heights", "measured": "0.470 against 0.550", "paper": "yes",
        "holds": "no"}
    top = rows["2. RAI of Ours at the top height (4 m) at least the paper's"]
    assert (top["measured"], top["paper"], top["holds"]) == ("+10.0%", "+47.7%", "no")


def test_the_paper_column_of_claim_3_is_the_data_sets_own(tmp_path: Path) -> None:
    """AIRs-Street's Pseudo-Labeling is level with Ground-only in the paper (Table 4: 0.480 both)."""
    main = runs(tmp_path, ground_only=GO, pseudo_labeling={2: 0.4, 3: 0.4, 4: 0.4}, ours={2: 0.6, 3: 0.6, 4: 0.6})
    level = by_claim(claims_table(main, paper=PaperNumbers(pseudo_labeling_rai=0.0)))
    row = level["3. Pseudo-Labeling not below Ground-only on the mean, as in the paper"]
    assert (row["paper"], row["holds"]) == ("+0.0%", "no")  # -11.1 % here: below, where the paper has it level
    row = by_claim(claims_table(main))["3. Pseudo-Labeling below Ground-only on the mean, as in the paper"]
    assert (row["paper"], row["holds"]) == ("-7.9%", "yes")


def test_a_dip_at_one_height_or_an_oracle_beaten_fails_its_claim(tmp_path: Path) -> None:
    main = runs(tmp_path, ground_only={2: 0.5, 3: 0.52, 4: 0.4}, ours={2: 0.6, 3: 0.5, 4: 0.75},
                oracle={2: 0.7, 3: 0.7, 4: 0.7})
    rows = by_claim(claims_table(main, paper=PaperNumbers(from_height=2)))
    assert rows["1. Ground-only falls steadily with height (2 to 4 m)"]["holds"] == "no"  # 2 -> 3 m rises
    above = rows["2. Ours above Ground-only at every height from 2 m up"]
    assert above["holds"] == "no" and "not at 3 m (-3.8%)" in str(above["measured"])
    bound = rows["5. the Oracle bounds every method at every height"]
    assert bound["holds"] == "no" and bound["measured"] == "not: Ours at 4 m"


def test_ablation_claims_compare_the_chains_they_are_named_for(tmp_path: Path) -> None:
    main = runs(tmp_path, ground_only=GO, ours={2: 0.5, 3: 0.5, 4: 0.5})
    ablations = runs(tmp_path / "ablations", ground_only=GO, ours={2: 0.5, 3: 0.5, 4: 0.5},
                     every_2={2: 0.5, 3: 0.5, 4: 0.5}, every_3={2: 0.5, 3: 0.5, 4: 0.51},
                     plain={2: 0.4, 3: 0.4, 4: 0.4}, no_nn={2: 0.6, 3: 0.6, 4: 0.6})
    rows = by_claim(claims_table(main, ablations, {1: "Ours", 2: "every_2", 3: "every_3"},
                                 {"MixView": "plain", "nearest-neighbour pseudo-labelling": "no_nn"}))
    sampling = rows["4. denser sampling helps (1 m ≥ 2 m ≥ 3 m intervals)"]
    assert sampling["holds"] == "no" and sampling["measured"] == "0.500 ≥ 0.500 ≥ 0.503"
    assert rows["4. MixView helps"]["holds"] == "yes"
    assert rows["4. nearest-neighbour pseudo-labelling helps"] == {
        "claim": "4. nearest-neighbour pseudo-labelling helps", "measured": "0.500 with, 0.600 without (no_nn; -16.7%)",
        "paper": "yes", "holds": "no"}
    with pytest.raises(ConfigError, match="ablation runs missing.*Fix: give each with --ablation"):
        claims_table(main, ablations, without={"MixView": "missing"})
    # a part dropped on top of another ablation's changes is compared with that ablation, not with Ours
    rows = by_claim(claims_table(main, ablations, without={"MixView (against every_3)": "no_nn"},
                                 against={"no_nn": "every_3"}))
    assert rows["4. MixView (against every_3) helps"] == {
        "claim": "4. MixView (against every_3) helps",
        "measured": "0.503 with (every_3), 0.600 without (no_nn; -16.1%)", "paper": "yes", "holds": "no"}
    with pytest.raises(ConfigError, match="ablation runs missing.*Fix: give each with --ablation"):
        claims_table(main, ablations, without={"MixView (against x)": "plain"}, against={"plain": "missing"})
    with pytest.raises(ConfigError, match="a run named 'Ours'.*Fix: name the runs with --run"):
        claims_table(runs(tmp_path, ground_only=GO))


def test_cli_reads_the_papers_numbers_and_refuses_unknown_ones(tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    from g2a.cli import main

    go, ours = (write_eval(tmp_path / f"{n}.csv", c) for n, c in (("go", GO), ("ours", {2: 0.5, 3: 0.5, 4: 0.5})))
    out = tmp_path / "claims.md"
    assert main(["paper", "claims", "--run", f"Ground-only={go}", "--run", f"Ours={ours}", "--paper",
                 "rai_mean=0.1", "--markdown", str(out)]) == 0
    lines = out.read_text().splitlines()
    assert lines[0] == "| claim | measured | paper | holds |"
    assert "| 2. mean RAI of Ours against Ground-only at least the paper's | +11.1% | +10.0% | yes |" in lines
    assert main(["paper", "claims", "--run", f"Ground-only={go}", "--run", f"Ours={ours}", "--paper",
                 "rai_men=0.1"]) == 2
    assert ("--paper rai_men: not a paper number. Fix: use one of classmix_rai, from_height, ground_only_drop, "
            "pseudo_labeling_rai, rai_mean, rai_top") in capsys.readouterr().err


def test_cli_takes_claim_4s_parts_from_the_config_for_the_ablations_given(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--parts-from-config finds each ablation's part by what it changes, as the workflow's claims rule does."""
    import yaml

    from g2a.cli import main

    flat = {2: 0.5, 3: 0.5, 4: 0.5}
    csv = {name: write_eval(tmp_path / f"{name}.csv", curve) for name, curve in
           (("go", GO), ("ours", flat), ("two", {2: 0.4, 3: 0.4, 4: 0.4}), ("plain", {2: 0.6, 3: 0.6, 4: 0.6}))}
    config = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    config["ablations"] = {"two": {"interval": 2}, "plain": {"train": {"unlabelled_loss": "none"}},
                           "absent": {"nearest_neighbour": False},
                           "two_no_nn": {"interval": 2, "nearest_neighbour": False}}
    config["paper"]["claims"] = {**config["paper"].get("claims", {}), "rai_mean": 0.1}
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(config))
    out = tmp_path / "claims.md"
    runs_ = ["--run", f"Ground-only={csv['go']}", "--run", f"Ours={csv['ours']}"]
    ablations = ["--ablation", f"Ours={csv['ours']}", "--ablation", f"two={csv['two']}", "--ablation",
                 f"plain={csv['plain']}"]
    assert main(["paper", "claims", "--config", str(path), *runs_, *ablations, "--parts-from-config",
                 "--markdown", str(out)]) == 0
    text = out.read_text()
    assert main(["paper", "claims", "--config", str(path), *runs_, *ablations, "--ablation",
                 f"two_no_nn={csv['plain']}", "--parts-from-config", "--markdown", str(out)]) == 0
    assert ("| 4. nearest-neighbour pseudo-labelling (against two) helps | 0.400 with (two), 0.600 without "
            "(two_no_nn; -33.3%) | yes | no |") in out.read_text()  # compared with `two`, the same changes but one
    assert "| 4. denser sampling helps (1 m ≥ 2 m intervals) | 0.500 ≥ 0.400 | yes | yes |" in text
    assert "| 4. MixView helps | 0.500 with, 0.600 without (plain; -16.7%) | yes | no |" in text
    assert "nearest-neighbour" not in text  # its ablation was not given
    assert "| +11.1% | +10.0% | yes |" in text  # the paper's number from paper.claims
    assert main(["paper", "claims", "--config", str(path), *runs_, "--parts-from-config", "--dataset", "airs",
                 "--markdown", str(out)]) == 0
    assert "| +11.1% | +16.9% | no |" in out.read_text()  # AIRs-Street's own (datasets.airs.claims)
    assert main(["paper", "claims", *runs_, *ablations, "--markdown", str(out)]) == 0
    assert "4. " not in out.read_text()  # without the flag, no parts: no claim 4
    capsys.readouterr()
    for unread in (["--config", str(path)], ["--dataset", "airs"]):  # read only with --parts-from-config
        assert main(["paper", "claims", *unread, *runs_, "--markdown", str(out)]) == 2
        assert f"claims reads {unread[0]} only with --parts-from-config" in capsys.readouterr().err


@pytest.mark.parametrize(("text", "message"), [
    (None, "no such eval CSV"),
    ("a,b\n1,2\n", "not an eval CSV"),  # a CSV, but not one `g2a eval` wrote
    ("model,sequence,height,miou\nN1,uav02,2,0.5\nN1,uav03,3\n", "row 3 has fewer cells than the header"),
    ("model,sequence,height,miou\nN1,uav02,2,0.5,9\n", "row 2 has more cells than the header"),
    ("model,sequence,height,miou\nN1,uav02,2,n/a\n", "row 2: miou is 'n/a', not a number"),
    (b"\x89PNG\r\n\x1a\n\xff\xfe", "cannot read it as an eval CSV (UnicodeDecodeError)"),  # a figure given
    ("dir", "cannot read it as an eval CSV (IsADirectoryError)"),
])
def test_a_missing_foreign_or_damaged_eval_csv_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        text: str | bytes | None, message: str) -> None:
    from g2a.cli import main

    bad = tmp_path / "ours.csv"
    if text == "dir":
        bad.mkdir()
    elif isinstance(text, bytes):
        bad.write_bytes(text)
    elif text is not None:
        bad.write_text(text)
    go = write_eval(tmp_path / "go.csv", GO)
    assert main(["paper", "claims", "--run", f"Ground-only={go}", "--run", f"Ours={bad}"]) == 2
    error = capsys.readouterr().err
    assert message in error and str(bad) in error
