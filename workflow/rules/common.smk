# Shared helpers of the rules: every path and decision comes from g2a.workflow (testable without Snakemake).
import json
from pathlib import Path

from g2a.config import dataset_spec
from g2a.workflow import Chain, MAIN_CHAIN, freeze_config, source_hash, stage_settings_dict
from g2a.errors import G2AError

RESULTS = Path(config.get("results", "results"))
MAX_STAGES = max(len(d["heights"]) for d in config["datasets"].values())
# `snakemake` with no target runs the main chain of these data sets
DEFAULT_TARGETS = [(name, len(config["datasets"][name]["heights"])) for name in config.get("default_datasets", ["synth"])]
# two training jobs on the same cores slow each other down 5x: train jobs get every core they are given
THREADS = config.get("threads", {"train": 2, "pseudolabel": 2, "eval": 2, "prepare": 1, "synth": 2})


# the effective config (files + --config overrides), frozen under a content-addressed name for the jobs
CONFIG_ARG = f"--config {freeze_config(config, RESULTS / '.config')}"


def chain_of(wildcards, name=MAIN_CHAIN):
    """The Chain of the data set named by the job's wildcards (with a clear error for an unknown one)."""
    try:
        return Chain(dataset_spec(config, wildcards.dataset), RESULTS, name)
    except G2AError as error:
        raise ValueError(str(error)) from None


def check_raw_data(wildcards):
    """The raw data a data set's frame stores are made from: the synth manifest, or the user's folder."""
    entry = config["datasets"].get(wildcards.dataset)
    if entry is None:
        raise ValueError(f"no data set {wildcards.dataset!r} in the config (known: {', '.join(config['datasets'])})")
    root = Path(entry["root"])
    if "synth" in entry:
        return str(root / "synth.json")
    if not root.is_dir():
        raise ValueError(
            f"data set {wildcards.dataset!r}: folder {root} not found. Put the {entry['layout']} data set there "
            "(download: see the README section 'Data', linked from "
            "github.com/FreeformRobotics/Progressive-Self-Distillation-for-Ground-to-Aerial-Perception-Knowledge-Transfer), "
            "or run the synthetic default instead: snakemake --cores 2 results/synth/eval_N10.csv"
        )
    return []
