"""The `quick` paper target: every table and figure of results/<ds>/paper/ from the tiny config, with the
right shape (rows per method, seed and height). The numbers of tiny runs mean nothing; their shape does."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from PIL import Image
from workflow_helpers import write_config

REPO = Path(__file__).resolve().parents[1]
PAPER = Path("results/synth/paper")
pytestmark = pytest.mark.slow


def read_csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A workdir where `snakemake results/synth/paper/index.md` ran on the tiny config (2 seeds), 1 thread a job."""
    workdir = tmp_path_factory.mktemp("paper")
    write_config(workdir)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}"}
    command = [sys.executable, "-m", "snakemake", "-s", str(REPO / "Snakefile"), "--profile",
               str(REPO / "profiles" / "default"), str(PAPER / "index.md"),
               "--configfile", str(workdir / "test.yaml")]  # last: --configfile takes every value after it
    result = subprocess.run(command, cwd=workdir, env=env, capture_output=True, text=True, timeout=1800)
    assert result.returncode == 0, result.stderr[-4000:]
    return workdir


def test_every_table_and_figure_is_made(paper: Path) -> None:
    config = yaml.safe_load((REPO / "config" / "test.yaml").read_text())
    index = (paper / PAPER / "index.md").read_text()
    for name in ("main_table", "generalisation", "adaptability", "progression", "ablations", "per_class", "claims",
                 "pseudolabel_quality"):
        assert (paper / PAPER / f"{name}.csv").is_file() and (paper / PAPER / f"{name}.md").is_file()
        assert (paper / PAPER / f"{name}.md").read_text().splitlines()[0] in index
    for name in ("miou_vs_height", "adaptability", "progression", "ablations", "qualitative"):
        with Image.open(paper / PAPER / f"{name}.png") as image:
            assert image.format == "PNG" and min(image.size) > 100
        assert f"]({name}.png)" in index
    assert config["paper"]["seeds"] == [0, 1]


def test_main_table_has_a_row_per_method_with_every_seed(paper: Path) -> None:
    rows = read_csv(paper / PAPER / "main_table.csv")
    assert [r["method"] for r in rows] == ["Ground-only", "Pseudo-Labeling", "ClassMix", "Ours",
                                           "Ours + ema_teacher", "Oracle"]
    assert {r["seeds"] for r in rows} == {"2"}
    heights = [k for k in rows[0] if k.startswith("uav")]
    assert heights == ["uav02 (2 m)", "uav03 (3 m)", "uav04 (4 m)"]
    for row in rows:
        assert 0.0 <= float(row["mean"]) <= 1.0 and float(row["mean_seed_std"]) >= 0.0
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
    assert width > height  # six columns (image, truth, 4 methods) against three rows of 32x48 frames
    log = (paper / "results/synth/logs/paper/qualitative.log").read_text()
    assert "wrote" in log
