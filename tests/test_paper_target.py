"""The `quick` paper target: every table and figure of results/<ds>/paper/ from the tiny config (one seed, on
top of the conftest's finished chain), with the right shape (rows per method, ablation and height); a dry run
with two seeds plans each seed's own runs. The numbers of tiny runs mean nothing; their shape does."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest
from PIL import Image
from workflow_helpers import copy_run, snakemake, write_config

REPO = Path(__file__).resolve().parents[1]
PAPER = Path("results/synth/paper")
pytestmark = pytest.mark.slow


def read_csv(path: Path) -> list[dict[str, str]]:
    """A table's rows; its first line is the `# g2a provenance` line, which every table must have."""
    with open(path, newline="") as handle:
        assert handle.readline().startswith("# g2a provenance: "), path
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def paper(tiny_chain: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A copy of the tiny chain's workdir where `snakemake results/synth/paper/index.md` then ran (1 seed)."""
    workdir = copy_run(tiny_chain, tmp_path_factory.mktemp("paper"))
    chain = sorted((workdir / "results/synth/ours").glob("N*.pt"))
    before = {path: path.stat().st_mtime_ns for path in chain}
    snakemake(workdir, str(PAPER / "index.md"))
    assert len(chain) == 4 and {path: path.stat().st_mtime_ns for path in chain} == before, \
        "the paper target reuses the chain that ran for eval_N4.csv"
    return workdir


def test_every_seed_gets_its_own_ground_only_chain_and_baselines(tmp_path: Path) -> None:
    """With two `paper.seeds` the paper target plans seed 1's copy of every main-table run (a dry run)."""
    write_config(tmp_path, paper={"seeds": [0, 1]})
    planned = snakemake(tmp_path, "-n", str(PAPER / "index.md")).stdout
    outputs = {word for line in planned.splitlines() if line.strip().startswith("output:")
               for word in line.split(":", 1)[1].replace(",", " ").split()}
    seed_1 = {f"results/synth/seeds/1/{name}" for name in (
        "N1.pt", "N4.pt", "eval_N1.csv", "eval_N4.csv", "eval_pseudo_labeling.csv", "eval_classmix.csv",
        "eval_oracle.csv")} | {"results/synth/variants/ema_teacher/seeds/1/eval_N4.csv"}
    assert seed_1 <= outputs, sorted(seed_1 - outputs)
    assert any("ablations/" in path for path in outputs), "the paper target plans its ablations"
    assert not any("ablations/" in path and "/seeds/1/" in path for path in outputs), "ablations: train.seed"


def test_every_table_and_figure_is_made(paper: Path) -> None:
    index = (paper / PAPER / "index.md").read_text()
    for name in ("main_table", "generalisation", "adaptability", "progression", "ablations", "per_class", "claims",
                 "pseudolabel_quality"):
        assert (paper / PAPER / f"{name}.csv").is_file() and (paper / PAPER / f"{name}.md").is_file()
        assert (paper / PAPER / f"{name}.md").read_text().splitlines()[0] in index
    for name in ("miou_vs_height", "adaptability", "progression", "ablations", "qualitative"):
        with Image.open(paper / PAPER / f"{name}.png") as image:
            assert image.format == "PNG" and min(image.size) > 100
            record = json.loads(image.text["g2a provenance"])  # written with the pixels, as trace reads it
        kind = json.loads(record["config_json"])["kind"]
        assert kind == ("main" if name == "miou_vs_height" else name) and json.loads(record["inputs_json"])
        assert f"]({name}.png)" in index


def test_main_table_has_a_row_per_method(paper: Path) -> None:
    rows = read_csv(paper / PAPER / "main_table.csv")
    assert [r["method"] for r in rows] == ["Ground-only", "Pseudo-Labeling", "ClassMix", "Ours",
                                           "Ours + ema_teacher", "Oracle"]
    assert {r["seeds"] for r in rows} == {"1"}
    heights = [k for k in rows[0] if k.startswith("uav")]
    assert heights == ["uav02 (2 m)", "uav03 (3 m)", "uav04 (4 m)"]
    for row in rows:
        assert 0.0 <= float(row["mean"]) <= 1.0 and math.isnan(float(row["mean_seed_std"]))  # one seed: no spread
    assert float(rows[0]["rai_mean"]) == 0.0
    generalisation = read_csv(paper / PAPER / "generalisation.csv")
    assert [r["method"] for r in generalisation] == [r["method"] for r in rows]


def test_sweeps_have_a_row_per_height_stage_and_ablation(paper: Path) -> None:
    adaptability = read_csv(paper / PAPER / "adaptability.csv")
    assert [float(r["max_height"]) for r in adaptability] == [2.0, 3.0, 4.0]
    assert set(adaptability[0]) == {"max_height", "Ground-only", "Pseudo-Labeling", "ClassMix", "Ours"}
    progression = read_csv(paper / PAPER / "progression.csv")
    assert [r["model"] for r in progression] == ["N1", "N2", "N3", "N4"]
    ablations = read_csv(paper / PAPER / "ablations.csv")
    assert [r["variant"] for r in ablations] == ["Ground-only", "Ours", "no_mixview", "no_nearest_neighbour",
                                                 "interval_2"]
    per_class = read_csv(paper / PAPER / "per_class.csv")
    assert [r["class"] for r in per_class] == ["Plant", "Building", "Road", "Sky", "Car", "Ground", "Fence",
                                               "Pole", "Others"]
    assert abs(sum(float(r["share"]) for r in per_class) - 1.0) < 1e-3


def test_pseudolabel_quality_has_a_row_per_shard_of_the_chain(paper: Path) -> None:
    lines = (paper / PAPER / "pseudolabel_quality.csv").read_text().splitlines()
    assert lines[0].startswith("# g2a provenance:")
    rows = list(csv.DictReader(lines[1:]))
    assert [r["shard"] for r in rows] == ["X2_by_N1", "X3_by_N2", "X2_by_N2", "X4_by_N3", "X3_by_N3"]
    assert all(0.0 <= float(r["miou"]) <= 1.0 and float(r["coverage"]) == 1.0 for r in rows)
    table = (paper / PAPER / "pseudolabel_quality.md").read_text().splitlines()
    assert [line.split(" | ")[0] for line in table[2:]] == ["| N2", "| N3", "| N4", "| all"]


def test_claims_have_a_row_per_claim_with_its_verdict(paper: Path) -> None:
    rows = read_csv(paper / PAPER / "claims.csv")
    claims = [r["claim"].split(" ")[0] for r in rows]
    assert claims == ["1.", "2.", "2.", "2.", "3.", "3.", "3.", "3.", "4.", "4.", "4.", "5.", "5.", "beyond"]
    assert rows[8]["claim"] == "4. denser sampling helps (1 m ≥ 2 m intervals)"  # interval_2, found by its setting
    assert rows[-1]["claim"].startswith("beyond the paper: Ours + ema_teacher above Ours")
    assert {r["holds"] for r in rows} <= {"yes", "no", "—"} and rows[2]["paper"] == "+20.8%"  # config.yaml's


def test_qualitative_figure_shows_every_method(paper: Path) -> None:
    with Image.open(paper / PAPER / "qualitative.png") as image:
        width, height = image.size
    # 1.9 inches a column at 120 dpi: six columns (image, truth, 4 methods); three rows of 32x48 frames
    assert (width, height) == (round(1.9 * 6 * 120), round((1.9 * 32 / 48 * 3 + 0.4) * 120))
    log = (paper / "results/synth/logs/paper/qualitative.log").read_text()
    assert "3 store(s) x 1 frame(s), columns: image, ground truth, Ground-only, Pseudo-Labeling, ClassMix, Ours" \
        in log
