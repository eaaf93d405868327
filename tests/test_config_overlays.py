"""The overlay configs in config/ validate once merged over config/config.yaml, as Snakemake merges them."""

from __future__ import annotations

import re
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


@pytest.mark.parametrize("overlay", sorted(p.name for p in CONFIG.glob("*.yaml") if p.name != "config.yaml"))
def test_overlay_validates(overlay: str) -> None:
    assert merged(overlay)["datasets"]["synth"]["heights"]


def test_paper_settings_train_no_ablation_twice() -> None:
    """Under paper.yaml (every stage from scratch) no ablation of the paper target is the method again or
    another ablation again: each changes a setting and no two change the same ones to the same values."""
    config = merged("paper.yaml")
    train = config["train"]

    def changes(name: str) -> tuple:
        entry = config["ablations"][name] or {}
        own = {k: v for k, v in (entry.get("train") or {}).items() if train.get(k) != v}
        rest = {k: v for k, v in entry.items() if k != "train" and v != {"nearest_neighbour": True, "interval": 1}[k]}
        return tuple(sorted({**own, **rest}.items()))

    rows = [changes(name) for name in config["paper"]["ablations"]]
    assert all(rows) and len(set(rows)) == len(rows), dict(zip(config["paper"]["ablations"], rows, strict=True))


def test_one_seed_runs_every_method_once_and_keeps_the_rest_of_paper() -> None:
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())["paper"]
    paper = merged("one_seed.yaml")["paper"]
    assert base["seeds"] != [0] and paper["seeds"] == [0]
    assert {k: v for k, v in paper.items() if k != "seeds"} == {k: v for k, v in base.items() if k != "seeds"}


@pytest.mark.parametrize(("overlay", "name", "entry"), [
    ("variant_confident.yaml", "confident", {"pseudolabel": {"confidence": 0.9}}),
    ("variant_ema.yaml", "ema_teacher", {"train": {"mixview_teacher": "ema"}}),
    ("variant_zoom_out.yaml", "zoom_out", {"train": {"scale": [0.5, 1.0]}}),
    ("variant_zoom_out_mild.yaml", "zoom_out_mild", {"train": {"scale": [0.8, 1.0]}}),
    ("variant_flip_labels.yaml", "flip_labels", {"pseudolabel": {"hflip": True}}),
    ("variant_tta_labels.yaml", "tta_labels", {"pseudolabel": {"scales": [1.0, 1.25, 1.5], "hflip": True}}),
])
def test_variant_overlay_adds_a_row_beside_the_configured_variants(overlay: str, name: str, entry: dict) -> None:
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())["variants"]
    assert name not in base
    assert merged(overlay)["variants"] == {**base, name: entry}


def test_stage_length_overlays_change_the_chains_stages_only() -> None:
    """short_stages.yaml is the old default (150) of every stage N_2 … with N_1 as then; the baselines keep theirs."""
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())
    short = merged("short_stages.yaml")
    assert base["train"]["iterations"] == 300 and short["train"]["iterations"] == 150
    assert short["stages"] == merged("short_ground.yaml")["stages"] and short["baselines"] == base["baselines"]
    assert merged("long_stages.yaml")["ablations"]["stages_600"] == {"train": {"iterations": 600}}


def test_short_ground_overlay_changes_n1_only() -> None:
    """short_ground.yaml is N_1 at the old default (800 iterations, now 2,400); nothing else changes."""
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())
    short_ground = merged("short_ground.yaml")
    assert base["stages"]["1"]["iterations"] == 2400 and short_ground["stages"] == {"1": {"iterations": 800}}
    assert {k: short_ground[k] for k in ("train", "baselines")} == {k: base[k] for k in ("train", "baselines")}


def test_ground_4800_overlay_changes_n1_only() -> None:
    """ground_4800.yaml is N_1 at twice the default (4,800 iterations); nothing else changes."""
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())
    long_ground = merged("ground_4800.yaml")
    assert long_ground["stages"] == {"1": {"iterations": 2 * base["stages"]["1"]["iterations"]}}
    assert {k: long_ground[k] for k in ("train", "baselines")} == {k: base[k] for k in ("train", "baselines")}


# a config file, then on the same line (or, in wrapped Markdown prose, the next) a word that is not an option
TARGET_AFTER = r"--configfile\s+(?P<file>\S+\.ya?ml){gap}(?P<next>[^\s`\\>|;&)#-][^\s`]*)"
DOCUMENTED = {"same line": re.compile(TARGET_AFTER.format(gap="[ \t]+")),
              "wrapped": re.compile(TARGET_AFTER.format(gap="(?:[ \t]+|[ \t]*\n[ \t]*)"))}


def documented_command_files(repo: Path) -> list[Path]:
    """The files whose text shows snakemake commands to copy: README, configs, scripts, Makefile."""
    return [repo / "README.md", repo / "Makefile", *sorted((repo / "config").glob("*.yaml")),
            *sorted((repo / "docs").glob("*.md")),
            *sorted((repo / "docs").rglob("*.sh")), *sorted((repo / "benchmarks").glob("*.py"))]


def test_snakemake_reads_every_word_after_configfile_as_a_config_file() -> None:
    """Why the check below exists: `--configfile a.yaml target` makes the target a config file."""
    from snakemake.cli import get_argument_parser

    parsed = get_argument_parser().parse_args(["--configfile", "config/one_seed.yaml", "results/x.csv"])
    assert not parsed.targets and [str(p) for p in parsed.configfile] == ["config/one_seed.yaml", "results/x.csv"]
    parsed = get_argument_parser().parse_args(["results/x.csv", "--configfile", "config/one_seed.yaml"])
    assert parsed.targets == ["results/x.csv"]


def test_snakemake_keeps_only_the_last_of_repeated_configfile_options() -> None:
    """Why docs/make_tables.sh and the overlays' comments put several overlays after one --configfile."""
    from snakemake.cli import get_argument_parser

    a, b = "config/variant_ema.yaml", "config/variant_tta_labels.yaml"
    repeated = get_argument_parser().parse_args(["results/x.csv", "--configfile", a, "--configfile", b])
    assert [str(p) for p in repeated.configfile] == [b]
    once = get_argument_parser().parse_args(["results/x.csv", "--configfile", a, b])
    assert [str(p) for p in once.configfile] == [a, b]


def test_no_documented_command_puts_a_target_after_configfile() -> None:
    repo = CONFIG.parent
    wrong = [f"{path.relative_to(repo)}: --configfile {m['file']} {m['next']}"
             for path in documented_command_files(repo)
             for m in DOCUMENTED["wrapped" if path.suffix == ".md" else "same line"].finditer(path.read_text())]
    assert not wrong, "put the targets before --configfile:\n" + "\n".join(wrong)
