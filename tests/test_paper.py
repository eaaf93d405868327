"""The paper's tables (g2a.paper) on hand-made eval CSVs, and which files the paper target reads."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from fixtures import fixture_config

from g2a.cli import main
from g2a.commands.paper import run_paper
from g2a.config import dataset_spec, validate
from g2a.errors import ConfigError, DataError
from g2a.paper import (
    Runs,
    ablation_table,
    adaptability_table,
    gap_closed,
    generalisation_table,
    main_table,
    per_class_table,
    progression_table,
    sample_std,
)
from g2a.provenance import provenance_attrs
from g2a.report import markdown_table, write_table
from g2a.workflow import Baselines, Chain, PaperPlan

CLASSES = ("Road", "Car")


def write_eval(path: Path, miou: dict[float, float], test: float | None = None,
               iou: dict[str, list[float]] | None = None) -> Path:
    """An eval CSV as `g2a eval` writes it: provenance line, a row per sequence (uavHH, test)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    record = json.dumps(provenance_attrs(kind="eval", config={"model": "N"}, inputs={}), sort_keys=True)
    lines = [f"# g2a provenance: {record}",
             "model,sequence,height,frames,miou,pixel_accuracy," + ",".join(f"iou_{c}" for c in CLASSES)]
    rows = [(f"uav{int(h):02d}", f"{h:.1f}", m) for h, m in miou.items()]
    if test is not None:
        rows.append(("test", "", test))
    for k, (sequence, height, m) in enumerate(rows):
        per_class = [iou[c][k] if iou else m for c in CLASSES]
        cells = ["" if math.isnan(v) else f"{v:.6f}" for v in per_class]
        lines.append(f"N,{sequence},{height},4,{m:.6f},0.9," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def test_std_is_the_sample_std_as_the_papers_table_3() -> None:
    table3 = [0.672, 0.616, 0.561, 0.519, 0.479, 0.446, 0.418, 0.388, 0.365]  # the paper's Ground-only row
    assert round(sample_std(table3), 3) == 0.105  # its std column (the population std would give 0.099)
    assert sample_std([0.2, 0.4]) == pytest.approx(0.1 * 2**0.5) and math.isnan(sample_std([0.5]))
    seeds = np.array([[0.2, 0.5], [0.4, 0.5]])  # (seeds, heights)
    np.testing.assert_allclose(sample_std(seeds, axis=0), [0.1 * 2**0.5, 0.0])
    assert np.isnan(sample_std(seeds[:1], axis=0)).all()  # one seed: no spread


def test_main_table_is_the_mean_over_seeds_with_the_papers_rai(tmp_path: Path) -> None:
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    ours = [write_eval(tmp_path / f"ours{s}.csv", {2: 0.5 + d, 3: 0.8 + d}) for s, d in enumerate((0.0, 0.1))]
    table = main_table([Runs("Ground-only", (go,)), Runs("Ours", tuple(ours))])
    row = table[1]
    assert row["seeds"] == 2
    assert row["uav02 (2 m)"] == pytest.approx(0.55) and row["uav03 (3 m)"] == pytest.approx(0.85)
    assert row["mean"] == pytest.approx(0.7)
    assert row["mean_seed_std"] == pytest.approx(0.05 * 2**0.5)  # seed means 0.65, 0.75: the sample std
    assert row["std_over_heights"] == pytest.approx(0.15 * 2**0.5)  # height means 0.55, 0.85
    assert math.isnan(table[0]["mean_seed_std"])  # one seed has no spread
    # RAI of the means (the paper's Appendix and its "0.599 vs 0.496 -> 20.8 %"), not the mean of RAIs
    assert row["rai_mean"] == pytest.approx(0.7 / 0.45 - 1, abs=1e-4)
    assert row["rai_top"] == pytest.approx(0.85 / 0.4 - 1, abs=1e-4)
    assert table[0]["rai_mean"] == 0.0


def test_report_summary_uses_the_same_rai_of_the_means(tmp_path: Path) -> None:
    from g2a.report import summary_table

    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4}, test=0.1)
    ours = write_eval(tmp_path / "ours.csv", {2: 0.5, 3: 0.6}, test=0.9)
    table = summary_table({"Ground-only": go, "Ours": ours})
    assert table[1]["mean"] == pytest.approx(0.55)  # flight heights only: the test sequence is a column
    assert table[1]["rai_vs_Ground-only"] == pytest.approx(0.55 / 0.45 - 1, abs=1e-4)
    assert table[1]["rai_vs_Ground-only"] == main_table([Runs("Ground-only", (go,)), Runs("Ours", (ours,))])[1][
        "rai_mean"]


def test_seeds_must_evaluate_the_same_sequences(tmp_path: Path) -> None:
    a = write_eval(tmp_path / "a.csv", {2: 0.5, 3: 0.4})
    b = write_eval(tmp_path / "b.csv", {2: 0.5})
    with pytest.raises(DataError, match="b.csv: evaluates"):
        main_table([Runs("Ground-only", (a, b))])


def test_a_reference_missing_from_the_runs_is_a_clear_error(tmp_path: Path, capsys) -> None:
    ours = write_eval(tmp_path / "ours.csv", {2: 0.5, 3: 0.4}, test=0.3)
    for kind in ("main", "generalisation", "ablations"):
        assert main(["paper", kind, "--run", f"Ours={ours}", "--csv", str(tmp_path / f"{kind}.csv")]) == 2
        err = capsys.readouterr().err
        assert "reference 'Ground-only' is not among the runs (Ours)" in err and "--reference NAME" in err, err
        assert not (tmp_path / f"{kind}.csv").exists()


def test_generalisation_uses_the_test_sequence_only(tmp_path: Path) -> None:
    go = write_eval(tmp_path / "go.csv", {2: 0.9}, test=0.2)
    ours = write_eval(tmp_path / "ours.csv", {2: 0.1}, test=0.3)
    table = generalisation_table([Runs("Ground-only", (go,)), Runs("Ours", (ours,))])
    assert table[1]["test_miou"] == pytest.approx(0.3)
    assert table[1]["rai"] == pytest.approx(0.5)
    with pytest.raises(DataError, match="x.csv: no test sequence"):
        generalisation_table([Runs("Ground-only", (write_eval(tmp_path / "x.csv", {2: 0.5}),))])


def test_gap_closed_is_the_share_of_the_oracle_gap(tmp_path: Path) -> None:
    table = [{"method": "Ground-only", "mean": 0.4}, {"method": "Ours", "mean": 0.5}, {"method": "Oracle",
                                                                                     "mean": 0.8}]
    assert gap_closed(table, "Ours") == pytest.approx(0.25)
    assert gap_closed(table, "Oracle") == pytest.approx(1.0)


def test_adaptability_averages_heights_up_to_the_maximum(tmp_path: Path) -> None:
    go = write_eval(tmp_path / "go.csv", {2: 0.6, 3: 0.4, 4: 0.2})
    n3 = write_eval(tmp_path / "n3.csv", {2: 0.7, 3: 0.5, 4: 0.0})
    n4 = write_eval(tmp_path / "n4.csv", {2: 0.7, 3: 0.6, 4: 0.5})
    table = adaptability_table({"Ground-only": {3.0: go, 4.0: go}, "Ours": {3.0: n3, 4.0: n4}})
    assert [r["max_height"] for r in table] == [3.0, 4.0]
    assert table[0]["Ground-only"] == pytest.approx(0.5) and table[0]["Ours"] == pytest.approx(0.6)
    assert table[1]["Ground-only"] == pytest.approx(0.4) and table[1]["Ours"] == pytest.approx(0.6)


def test_progression_and_ablations(tmp_path: Path) -> None:
    n1 = write_eval(tmp_path / "n1.csv", {2: 0.5, 3: 0.3}, test=0.2)
    n2 = write_eval(tmp_path / "n2.csv", {2: 0.6, 3: 0.4}, test=0.3)
    table = progression_table({2: n2, 1: n1})
    assert [r["model"] for r in table] == ["N1", "N2"]
    assert table[1]["uav03"] == pytest.approx(0.4) and table[1]["test"] == pytest.approx(0.3)
    assert table[1]["mean"] == pytest.approx(0.5)
    ablations = ablation_table([Runs("Ground-only", (n1,)), Runs("no_mixview", (n2,))])
    assert ablations[1]["mean"] == pytest.approx(0.5) and ablations[1]["rai_mean"] == pytest.approx(0.25)
    assert math.isnan(ablations[1]["mean_seed_std"])  # one seed
    assert "| no_mixview | 1 | 0.500 | — |" in markdown_table(ablations)
    seeds = ablation_table([Runs("Ground-only", (n1,)), Runs("no_mixview", (n1, n2))])[1]
    assert seeds["seeds"] == 2 and seeds["mean"] == pytest.approx(0.45)
    assert seeds["mean_seed_std"] == pytest.approx(0.05 * 2**0.5)  # the seeds' means over heights: 0.4 and 0.5


def summary(heights: dict[str, tuple[float, dict[str, float]]], test: dict[str, float] | None = None) -> dict:
    """A `g2a inspect --json` summary's class shares: sequence -> (labelled pixels, shares), and the test's."""
    return {"heights": [{"sequence": s, "labelled_pixels": n, "class_shares": shares}
                        for s, (n, shares) in heights.items()],
            "test": None if test is None else {"labelled_pixels": 10, "class_shares": test}}


def test_per_class_iou_is_the_test_sequences_with_its_shares(tmp_path: Path) -> None:
    """Table 8 is "on the AirSim-Drone test set": the test row (one confusion matrix) and the test list's shares."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.5}, test=0.1,
                    iou={"Road": [0.8, 0.6, 0.4], "Car": [0.2, float("nan"), 0.1]})
    ours = write_eval(tmp_path / "ours.csv", {2: 0.5, 3: 0.5}, test=0.1,
                      iou={"Road": [0.9, 0.9, 0.5], "Car": [0.3, 0.5, 0.3]})
    shares = summary({"uav02": (1, {"Road": 0.5, "Car": 0.5}), "uav03": (1, {"Road": 0.5, "Car": 0.5})},
                     test={"Road": 0.9, "Car": 0.1})
    road, car = per_class_table({"Ground-only": go, "Ours": ours}, shares)
    assert road["share"] == pytest.approx(0.9) and road["Ground-only"] == pytest.approx(0.4)
    assert road["Ours"] == pytest.approx(0.5) and car["rai"] == pytest.approx(2.0)


def test_per_class_iou_without_a_test_sequence_is_averaged_over_flight_heights(tmp_path: Path) -> None:
    """Table 9 (AIRs-Street, UAV02 to UAV09): each height's IoU averaged, a class a height lacks (NaN) left out;
    the shares pooled over those heights' labelled pixels."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.5}, iou={"Road": [0.8, 0.6], "Car": [0.2, float("nan")]})
    ours = write_eval(tmp_path / "ours.csv", {2: 0.5, 3: 0.5}, iou={"Road": [0.9, 0.9], "Car": [0.3, 0.5]})
    shares = summary({"car00": (100, {"Road": 0.0, "Car": 1.0}), "uav02": (3, {"Road": 1.0, "Car": 0.0}),
                      "uav03": (1, {"Road": 0.6, "Car": 0.4})})
    road, car = per_class_table({"Ground-only": go, "Ours": ours}, shares)
    assert road["share"] == pytest.approx(0.9) and car["share"] == pytest.approx(0.1)  # the ground left out
    assert road["Ground-only"] == pytest.approx(0.7) and road["Ours"] == pytest.approx(0.9)
    assert car["Ground-only"] == pytest.approx(0.2) and car["rai"] == pytest.approx(1.0)
    with pytest.raises(ConfigError, match="no class shares of uav02, uav03"):
        per_class_table({"Ground-only": go}, summary({"uav02": (3, {"Road": 1.0, "Car": 0.0})}))
    other = write_eval(tmp_path / "other.csv", {2: 0.5, 4: 0.5})
    with pytest.raises(DataError, match="the same sequences"):
        per_class_table({"Ground-only": go, "Ours": other}, shares)


def test_cli_writes_csv_markdown_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    import argparse

    from g2a.cli import build_parser

    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4}, test=0.3)
    ours = write_eval(tmp_path / "ours.csv", {2: 0.55, 3: 0.5}, test=0.35)
    oracle = write_eval(tmp_path / "oracle.csv", {2: 0.7, 3: 0.7}, test=0.6)
    args: argparse.Namespace = build_parser().parse_args(
        ["paper", "main", "--run", f"Ground-only={go}", "--run", f"Ours={ours},{ours}", "--run",
         f"Oracle={oracle}", "--csv", str(tmp_path / "t.csv"), "--markdown", str(tmp_path / "t.md"),
         "--plot", str(tmp_path / "t.png")])
    assert run_paper(args) == 0
    md = (tmp_path / "t.md").read_text().splitlines()
    assert md[0].startswith("| method | seeds |") and "oracle_gap_closed" in md[0]
    assert len(md) == 5 and "| Ours | 2 |" in md[3]
    assert (tmp_path / "t.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Ours" in capsys.readouterr().out
    from g2a.trace import trace

    for made in (tmp_path / "t.csv", tmp_path / "t.png"):  # both record the eval CSVs they were made from
        lines = trace(made)
        assert lines[0].startswith(f"{made}  [table, g2a ") and "CHANGED" not in "\n".join(lines)
        assert [line.strip().split("  ")[0] for line in lines[1:]] == sorted(map(str, (go, oracle, ours)))
        assert all("[eval, g2a " in line for line in lines[1:])  # each eval CSV's own record, read
    oracle.write_text(oracle.read_text().replace("0.700000", "0.800000", 1))
    assert any(str(oracle) in line and "CHANGED since" in line for line in trace(tmp_path / "t.csv"))


# --- which files the paper target reads --------------------------------------------------------------
@pytest.fixture
def plan(tmp_path: Path) -> PaperPlan:
    config = fixture_config(tmp_path, "airsim", heights=(1, 2, 3, 4))
    config.update({"train": {"seed": 0}, "paper": {"seeds": [0, 3]},
                   "variants": {"confident": {"pseudolabel": {"confidence": 0.9}}},
                   "ablations": {"interval_2": {"interval": 2}}})
    return PaperPlan(dataset_spec(config, "fixture"), Path("results"), config)


R = Path("results/fixture")


def test_main_rows_cover_every_method_and_seed(plan: PaperPlan) -> None:
    runs = dict(plan.main_runs())
    assert list(runs) == ["Ground-only", "Pseudo-Labeling", "ClassMix", "Ours", "Ours + confident", "Oracle"]
    assert runs["Ours"] == [R / "eval_N4.csv", R / "seeds/3/eval_N4.csv"]
    assert runs["Ground-only"] == [R / "eval_N1.csv", R / "seeds/3/eval_N1.csv"]
    assert runs["Ours + confident"] == [R / "variants/confident/eval_N4.csv",
                                        R / "variants/confident/seeds/3/eval_N4.csv"]
    assert runs["Oracle"][1] == R / "seeds/3/eval_oracle.csv"


def test_ablation_rows_take_the_ablation_seeds(plan: PaperPlan) -> None:
    runs = dict(plan.ablation_runs())
    assert runs == {"Ground-only": [R / "eval_N1.csv"], "Ours": [R / "eval_N4.csv"],
                    "interval_2": [R / "ablations/interval_2/eval_N2.csv"]}  # heights 1 and 3; train.seed alone
    three = PaperPlan(plan.spec, plan.results, {**plan.config, "paper": {"seeds": [0], "ablation_seeds": [0, 5]}})
    runs = dict(three.ablation_runs())
    assert runs["Ground-only"] == [R / "eval_N1.csv", R / "seeds/5/eval_N1.csv"]
    assert runs["Ours"] == [R / "eval_N4.csv", R / "seeds/5/eval_N4.csv"]
    assert runs["interval_2"] == [R / "ablations/interval_2/eval_N2.csv",
                                  R / "ablations/interval_2/seeds/5/eval_N2.csv"]
    assert three.seed_chain("ablations/interval_2", 5).settings(three.config, 2)["seed"] == 5


def test_no_oracle_row_without_labels_of_the_flight_heights(tmp_path: Path) -> None:
    config = fixture_config(tmp_path, "airs")
    plan = PaperPlan(dataset_spec(config, "fixture"), Path("results"), config)
    assert not plan.has_oracle and "Oracle" not in dict(plan.main_runs())


def test_a_data_set_without_a_test_sequence_or_with_fewer_stages_gets_the_tables_it_can_have(
        tmp_path: Path, plan: PaperPlan) -> None:
    """AIRs-Street: no test sequence, so no Table 5 (in the outputs or the index); the config's maximum stages
    of Fig. 8 past its chain are left out, and none within it, or one below 2, is a config error."""
    config = fixture_config(tmp_path, "airs", heights=(1, 2, 3))
    config["paper"] = {"adaptability_stages": [2, 3, 7, 10]}
    airs = PaperPlan(dataset_spec(config, "fixture"), Path("results"), config)
    assert not airs.has_test and airs.adaptability_stages() == [2, 3]
    assert not any("generalisation" in str(path) for path in airs.outputs() + [f for _, f in airs.sections()])
    assert plan.has_test and Path("results/fixture/paper/generalisation.md") in [f for _, f in plan.sections()]
    for stages, message in (([7, 10], "has stages 2..3"), ([1, 3], "at least 2")):
        config["paper"] = {"adaptability_stages": stages}
        with pytest.raises(ConfigError, match=message):
            PaperPlan(dataset_spec(config, "fixture"), Path("results"), config).adaptability_stages()


def test_a_data_sets_own_claims_override_the_papers_airsim_numbers(tmp_path: Path) -> None:
    config = fixture_config(tmp_path, "airs", heights=(1, 2, 3))
    config["datasets"]["fixture"]["claims"] = {"rai_top": 0.322, "from_height": 2}
    config["paper"] = {"claims": {"rai_mean": 0.208, "rai_top": 0.477}}
    plan = PaperPlan(dataset_spec(validate(config), "fixture"), Path("results"), config)
    assert plan.claim_numbers() == {"rai_mean": 0.208, "rai_top": 0.322, "from_height": 2.0}


def test_a_seed_chain_trains_its_own_ground_only_model(plan: PaperPlan) -> None:
    seed = plan.chain("seeds/3")
    assert seed.checkpoint(1) == R / "seeds/3/N1.pt" and seed.checkpoint(2) == R / "seeds/3/N2.pt"
    assert seed.settings(plan.config, 1)["seed"] == 3 and seed.settings(plan.config, 3)["seed"] == 3
    variant = plan.chain("variants/confident/seeds/3")
    assert variant.checkpoint(1) == R / "seeds/3/N1.pt"  # shared by every chain of seed 3
    assert variant.checkpoint(4) == R / "variants/confident/seeds/3/N4.pt"
    assert variant.pseudolabel_options(plan.config)["confidence"] == 0.9
    assert plan.chain().checkpoint(1) == R / "ours/N1.pt"
    baselines = Baselines.of_dirs(plan.spec, Path("results"), plan.config, "seeds/3/", "")
    assert baselines.checkpoint("oracle") == R / "seeds/3/baselines/oracle.pt"
    assert baselines.checkpoint("ground_only") == R / "seeds/3/N1.pt"
    assert baselines.eval_csv("classmix") == R / "seeds/3/eval_classmix.csv"


def test_adaptability_trains_baselines_up_to_each_height(plan: PaperPlan) -> None:
    curves = {(m, h): p for m, h, p in plan.adaptability_curves()}
    assert curves[("Ours", 3.0)] == R / "eval_N3.csv"
    assert curves[("ClassMix", 3.0)] == R / "baselines/upto3/eval_classmix.csv"
    assert curves[("ClassMix", 4.0)] == R / "eval_classmix.csv"  # the top height: the main table's model
    upto = Baselines(plan.chain(), 3)
    labelled, unlabelled = upto.sources("pseudo_labeling")
    assert [store.name for store, _ in labelled] == ["car00.h5", "uav02.h5", "uav03.h5"]
    assert upto.checkpoint("pseudo_labeling") == R / "baselines/upto3/pseudo_labeling.pt"
    assert [s.name for s in Baselines(plan.chain(), 3).sources("classmix")[1]] == ["uav02.h5", "uav03.h5"]


def test_unknown_names_in_paper_options_are_config_errors(plan: PaperPlan) -> None:
    bad = PaperPlan(plan.spec, plan.results, {**plan.config, "paper": {"variants": ["nope"]}})
    with pytest.raises(ConfigError, match="paper.variants names nope"):
        bad.main_runs()
    with pytest.raises(ConfigError, match="unknown chain"):
        Chain.from_config(plan.spec, plan.results, plan.config, "nonsense/x")
    bad = PaperPlan(plan.spec, plan.results, {**plan.config, "paper": {"qualitative": {"heights": [7]}}})
    with pytest.raises(ConfigError, match="not evaluation heights"):
        bad.qualitative_stores()


def test_claims_find_the_ablations_by_what_they_change(plan: PaperPlan) -> None:
    assert plan.claim_ablations() == ({1: "Ours", 2: "interval_2"}, {}, {})
    ablations = {"every_3": {"interval": 3}, "plain": {"train": {"unlabelled_loss": "none"}},
                 "no_nn": {"nearest_neighbour": False}, "mixed": {"interval": 2, "nearest_neighbour": False},
                 "public": {"train": {"unlabelled_loss": "mixview_public"}},
                 "cold": {"train": {"init": "scratch"}},
                 "cold_no_nn": {"nearest_neighbour": False, "train": {"init": "scratch"}},
                 "cold_plain": {"train": {"init": "scratch", "unlabelled_loss": "none"}}}
    other = PaperPlan(plan.spec, plan.results, {**plan.config, "ablations": ablations,
                                                "paper": {"claims": {"rai_mean": 0.5}}})
    # "mixed" drops nearest-neighbour pseudo-labels on top of an interval-2 chain, which is not among them
    assert other.claim_ablations() == (
        {1: "Ours", 3: "every_3"},
        {"MixView": "plain", "nearest-neighbour pseudo-labelling": "no_nn",
         "nearest-neighbour pseudo-labelling (against cold)": "cold_no_nn", "MixView (against cold)": "cold_plain"},
        {"cold_no_nn": "cold", "cold_plain": "cold"})
    assert other.claim_numbers() == {"rai_mean": 0.5}
    alone = PaperPlan(plan.spec, plan.results, {**plan.config, "ablations": {"plain": ablations["plain"]}})
    assert alone.claim_ablations() == ({}, {"MixView": "plain"}, {})  # one interval is no sampling claim


def test_the_default_configs_ablations_each_test_a_part_of_claim_4(plan: PaperPlan) -> None:
    """config.yaml's ablations, found by what they change: every sampling interval and dropped part has its claim."""
    import yaml

    config = yaml.safe_load((Path(__file__).resolve().parents[1] / "config" / "config.yaml").read_text())
    ablations = config["ablations"]
    default = PaperPlan(plan.spec, plan.results, {**plan.config, "ablations": ablations})
    assert default.claim_ablations() == (
        {1: "Ours", 2: "interval_2", 3: "interval_3"},
        {"MixView": "no_mixview", "nearest-neighbour pseudo-labelling": "no_nearest_neighbour",
         "nearest-neighbour pseudo-labelling (against scratch)": "scratch_no_nearest_neighbour"},
        {"scratch_no_nearest_neighbour": "scratch"})


def test_qualitative_defaults_to_lowest_middle_and_top_height(tmp_path: Path) -> None:
    config = fixture_config(tmp_path, "airsim", heights=(1, 2, 3, 4, 5, 6, 7))  # six flight heights
    plan = PaperPlan(dataset_spec(config, "fixture"), Path("results"), config)
    assert [label for label, _ in plan.qualitative_stores()] == ["2 m", "5 m", "7 m"]
    chosen = PaperPlan(plan.spec, plan.results, {**config, "paper": {"qualitative": {"heights": [6, 3]}}})
    assert [label for label, _ in chosen.qualitative_stores()] == ["6 m", "3 m"]


def test_every_paper_output_is_under_paper(plan: PaperPlan) -> None:
    assert plan.outputs() and all(p.parent == R / "paper" for p in plan.outputs())


@pytest.mark.parametrize(("summary", "message"), [
    ("{not json", "not a readable JSON summary"),
    (json.dumps({"class_shares": {"Road": 1.0}}), "no class shares of uav02"),  # not `g2a inspect --json`'s layout
])
def test_per_class_refuses_a_summary_without_the_splits_shares(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                            summary: str, message: str) -> None:
    from g2a.cli import main

    shares = tmp_path / "summary.json"
    shares.write_text(summary)
    go = write_eval(tmp_path / "go.csv", {2: 0.5})
    out = tmp_path / "per_class.csv"
    assert main(["paper", "per-class", "--eval", f"Ground-only={go}", "--shares", str(shares),
                 "--csv", str(out)]) == 2
    error = capsys.readouterr().err
    assert message in error and str(shares) in error
    assert not out.exists()


def test_ablation_rai_compares_unrounded_means(tmp_path: Path) -> None:
    """The reference's own RAI is 0, and the rows keep the means unrounded (0.123457, not 0.1235)."""
    n1 = write_eval(tmp_path / "n1.csv", {2: 0.123456, 3: 0.123458}, test=0.2)
    n2 = write_eval(tmp_path / "n2.csv", {2: 0.2, 3: 0.2}, test=0.3)
    table = ablation_table([Runs("Ground-only", (n1,)), Runs("no_mixview", (n2,))])
    assert table[0]["mean"] == pytest.approx(0.123457) and table[0]["rai_mean"] == 0.0
    assert table[1]["rai_mean"] == pytest.approx(0.2 / 0.123457 - 1)
    assert markdown_table(table).splitlines()[2] == "| Ground-only | 1 | 0.123 | — | 0.200 | 0.000 |"


def test_tables_round_once_in_markdown_and_to_six_decimals_in_csv(tmp_path: Path) -> None:
    """A mean of 0.394466 reads 0.394 (rounded to 4 digits first, it read 0.395) and 0.394466 in the CSV."""
    n1 = write_eval(tmp_path / "n1.csv", {2: 0.394466, 3: 0.394466}, test=0.2)
    table = ablation_table([Runs("Ground-only", (n1,))])
    assert markdown_table(table).splitlines()[2].startswith("| Ground-only | 1 | 0.394 |")
    write_table(tmp_path / "table.csv", table)
    assert (tmp_path / "table.csv").read_text().splitlines()[1].startswith("Ground-only,1,0.394466,nan,")


def test_plot_writes_the_summary_and_the_height_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`g2a plot` (make run's report): CSV, Markdown and PNG, the columns in height order, the test one last."""
    from PIL import Image

    go = write_eval(tmp_path / "go.csv", {3: 0.4, 2: 0.5}, test=0.1)
    ours = write_eval(tmp_path / "ours.csv", {3: 0.6, 2: 0.5}, test=0.9)
    out = {name: tmp_path / f"summary.{name}" for name in ("csv", "md", "png")}
    assert main(["plot", "--eval", f"Ground-only={go}", "--eval", f"Ours={ours}", "--plot", str(out["png"]),
                 "--table", str(out["csv"]), "--markdown", str(out["md"])]) == 0
    provenance, header = out["csv"].read_text().splitlines()[:2]
    assert provenance.startswith("# g2a provenance: ") and str(go) in provenance
    assert header == "model,uav02,uav03,test,mean,std,rai_vs_Ground-only"
    assert out["md"].read_text() == capsys.readouterr().out and "| Ours | 0.500 | 0.600 | 0.900 | 0.550 |" in \
        out["md"].read_text()
    with Image.open(out["png"]) as image:
        assert image.format == "PNG" and min(image.size) > 100
    capsys.readouterr()
    assert main(["plot", "--eval", str(go), "--plot", str(out["png"]), "--table", str(out["csv"])]) == 2
    assert "is not NAME=CSV" in capsys.readouterr().err


def test_a_table_traces_a_damaged_input_record_as_unreadable(tmp_path: Path) -> None:
    """An eval CSV whose provenance line is broken is shown as unreadable, not as a file g2a did not write."""
    from g2a.trace import trace

    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    go.write_text("# g2a provenance: {not json\n" + go.read_text().split("\n", 1)[1])
    assert main(["paper", "main", "--run", f"Ground-only={go}", "--csv", str(tmp_path / "t.csv")]) == 0
    (line,) = trace(tmp_path / "t.csv")[1:]
    assert line.strip().startswith(f"{go}  [unreadable: cannot read its provenance")


def test_a_sequence_without_an_miou_is_named(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """An eval list whose labels are all ignored has no mIoU (an empty cell): the CSV and sequence are named."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    go.write_text(go.read_text().replace("uav03,3.0,4,0.400000", "uav03,3.0,4,"))
    with pytest.raises(DataError, match="no mIoU for uav03") as error:
        main_table([Runs("Ground-only", (go,))])
    assert str(go) in str(error.value)


def test_an_option_the_kind_does_not_read_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """All kinds share one parser: --reference given to claims, or --csv to index, would silently do nothing."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    for args, flag in ((["progression", "--stage", f"1={go}", "--reference", "Ours"], "--reference"),
                       (["index", "--section", f"t={go}", "--markdown", str(tmp_path / "i.md"), "--csv", "x.csv"],
                        "--csv"),
                       (["main", "--run", f"Ground-only={go}", "--frames", "3"], "--frames"),
                       (["main", "--run", f"Ground-only={go}", "--config", "other.yaml"], "--config")):
        capsys.readouterr()
        assert main(["paper", *args]) == 2
        assert f"does not read {flag}" in capsys.readouterr().err
    assert main(["paper", "progression", "--stage", f"1={go}"]) == 0


def test_what_a_kind_needs_and_malformed_names_are_refused_before_any_output(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """No option to build from, a name given twice (one file kept, both recorded), a stage or a height that is no
    number, or --plot to a kind without a figure: one line each, and nothing written."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    out = ["--csv", str(tmp_path / "t.csv"), "--markdown", str(tmp_path / "t.md")]
    for args, message in ((["progression"], "`g2a paper progression` needs --stage"),
                          (["adaptability"], "needs --curve"), (["per-class"], "needs --eval and --shares"),
                          (["qualitative", "--plot", str(tmp_path / "q.png")],
                           "needs --model and --store and --dataset"),
                          (["main", "--run", f"Ground-only={go}", "--run", f"Ground-only={go}"],
                           "--run names 'Ground-only' twice"),
                          (["progression", "--stage", f"N3={go}"], "--stage I=CSV needs a whole number I"),
                          (["adaptability", "--curve", f"Ours@top={go}"], "is not METHOD@HEIGHT=CSV"),
                          (["generalisation", "--run", f"Ground-only={go}", "--plot", str(tmp_path / "g.png")],
                           "makes no figure")):
        capsys.readouterr()
        assert main(["paper", *args, *(out if args[0] != "qualitative" else [])]) == 2, args
        assert message in capsys.readouterr().err, args
        assert not list(tmp_path.glob("[tgq].*")), args


def test_the_index_links_a_figure_from_the_pages_folder(tmp_path: Path) -> None:
    figure = tmp_path / "report" / "plot.png"
    figure.parent.mkdir()
    figure.write_bytes(b"png")
    page = tmp_path / "paper" / "index.md"
    page.parent.mkdir()
    assert main(["paper", "index", "--section", f"Fig={figure}", "--markdown", str(page)]) == 0
    assert "![Fig](../report/plot.png)" in page.read_text()


def test_runs_on_other_heights_are_not_compared(tmp_path: Path) -> None:
    """A run evaluated on other flight heights than Ground-only would get a mean and a top over other heights."""
    go = write_eval(tmp_path / "go.csv", {2: 0.5, 3: 0.4})
    ours = write_eval(tmp_path / "ours.csv", {2: 0.5, 3: 0.6, 4: 0.5})
    with pytest.raises(DataError, match="same heights"):
        main_table([Runs("Ground-only", (go,)), Runs("Ours", (ours,))])
