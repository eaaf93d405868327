"""The overlay configs in config/ validate once merged over config/config.yaml, as Snakemake merges them."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from snakemake.utils import update_config

from g2a.config import validate

CONFIG = Path(__file__).resolve().parents[1] / "config"


def merged(overlay: str) -> dict:
    """config.yaml with `overlay` merged over it (snakemake --configfile config/<overlay>)."""
    config = yaml.safe_load((CONFIG / "config.yaml").read_text())
    update_config(config, yaml.safe_load((CONFIG / overlay).read_text()))
    return validate(config, CONFIG / overlay)


@pytest.mark.parametrize("overlay", ["paper.yaml", "one_seed.yaml", "variant_confident.yaml", "long_stages.yaml",
                                     "short_stages.yaml"])
def test_overlay_validates(overlay: str) -> None:
    assert merged(overlay)["datasets"]["synth"]["heights"]


def test_one_seed_runs_every_method_once_and_keeps_the_rest_of_paper() -> None:
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())["paper"]
    paper = merged("one_seed.yaml")["paper"]
    assert base["seeds"] != [0] and paper["seeds"] == [0]
    assert {k: v for k, v in paper.items() if k != "seeds"} == {k: v for k, v in base.items() if k != "seeds"}


def test_variant_overlay_adds_a_row_beside_the_configured_variants() -> None:
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())["variants"]
    variants = merged("variant_confident.yaml")["variants"]
    assert "confident" not in base
    assert variants == {**base, "confident": {"pseudolabel": {"confidence": 0.9}}}


def test_stage_length_overlays_change_the_chains_stages_only() -> None:
    """short_stages.yaml is the old default (150) of every stage N_2 …; N_1 and the baselines keep theirs."""
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())
    short = merged("short_stages.yaml")
    assert base["train"]["iterations"] == 300 and short["train"]["iterations"] == 150
    assert short["stages"] == base["stages"] and short["baselines"] == base["baselines"]
    assert merged("long_stages.yaml")["ablations"]["stages_600"] == {"train": {"iterations": 600}}
