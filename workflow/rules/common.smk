# Shared helpers of the rules: every path and decision comes from g2a.workflow (testable without Snakemake).
import json
import shlex
import sys
from pathlib import Path

from g2a.config import dataset_spec, default_datasets, default_threads, most_stages
from g2a.workflow import (
    MAIN_CHAIN,
    Baselines,
    Chain,
    PaperPlan,
    baseline_settings_dict,
    expand_stage_patterns,
    frame_list_csvs,
    freeze_config,
    prepare_params,
    pseudolabel_args,
    raw_data_stamps,
    stage_numbers_without_rules,
    synth_params,
    training_params,
    train_launcher,
)
from g2a.provenance import source_hash
from g2a.errors import G2AError

def check_config_before_jobs():
    """What the schema cannot say (heights in order, known encoder and data sets), before any job starts."""
    from snakemake.exceptions import WorkflowError

    from g2a.config import check_config, normalize_stage_keys
    from g2a.errors import ConfigError

    try:
        normalize_stage_keys(config, "the workflow config")  # `stages: {3: ...}`: the rules look stage 3 up as "3"
        check_config(config, "the workflow config")
    except ConfigError as error:
        raise WorkflowError(str(error)) from None
    if Path(config.get("results", "results")) != Path("results"):
        # the rules' file patterns are literal results/... paths (Snakemake matches targets against them)
        raise WorkflowError(
            f"the workflow config: results is {config['results']!r}, but the workflow writes under results/ "
            "of its working directory. Fix: leave `results: results` and run snakemake with "
            "--directory DIR to put results/ (and data/) under DIR"
        )


check_config_before_jobs()
RESULTS = Path(config.get("results", "results"))
MAX_STAGES = most_stages(config)
# `snakemake` with no target runs the main chain of these data sets (default: synth, else every data set)
DEFAULT_TARGETS = [(name, len(config["datasets"][name]["heights"])) for name in default_datasets(config)]


def expand_stage_overrides():
    """A profile's `train_*`, `pseudolabel_*`, `eval_*` entries of set-threads / set-resources, given to every
    stage's rule (train_1 … train_n for this config's n heights) that the profile does not name itself."""
    from snakemake.exceptions import WorkflowError

    from g2a.errors import ConfigError

    settings = workflow.resource_settings
    # Snakemake 9 (pinned) looks a rule's overrides up by its exact name in these parsed forms of the options;
    # a rule's own resources go over its pattern's key by key, its own threads replace the pattern's
    for attribute, option, by_key in (
        ("_parsed_overwrite_threads", "set-threads", False),
        ("_parsed_overwrite_resources", "set-resources", True),
    ):
        if not hasattr(settings, attribute):
            raise WorkflowError(f"this Snakemake has no {attribute}: g2a's {option} patterns need the pinned Snakemake "
                                "(environment.lock). Fix: `make env`, or name each stage's rule in the profile")
        try:
            expanded = expand_stage_patterns(getattr(settings, attribute), MAX_STAGES, option, by_key)
        except ConfigError as error:
            raise WorkflowError(str(error)) from None
        setattr(settings, attribute, expanded)


expand_stage_overrides()
# two training jobs on the same cores slow each other down 5x: train jobs get every core they are given
THREADS = {**default_threads(), **config.get("threads", {})}


# the effective config (files + --config overrides) that the jobs' g2a commands read; which settings
# decide a rerun is told by each rule's params, not by this file
_effective, _snapshot = freeze_config(config, RESULTS / ".config" / "effective.yaml")
CONFIG_FILE = str(_effective)
# ... and each job reads this run's snapshot of it (named by its hash, never rewritten), not whatever a later
# invocation in the folder wrote there: g2a.config.planned_config. (A shell prefix is not part of a rule's
# code, so it reruns nothing; bash's strict mode is Snakemake's default prefix, kept.)
# The jobs' `g2a` is the one beside the Python running Snakemake when nothing else on PATH is (`.venv/bin/snakemake`
# without activating .venv); appended, so that an activated environment or a rule's conda env comes first.
_BIN = Path(sys.executable).parent
shell.prefix(f"set -euo pipefail; export G2A_EFFECTIVE_CONFIG={shlex.quote(str(_effective))} "
             f"G2A_CONFIG_SNAPSHOT={shlex.quote(str(_snapshot))} PATH=\"$PATH\":{shlex.quote(str(_BIN))}; ")


def planned(build):
    """`build()` while the workflow is planned: a G2AError (its message names the file or key and the fix)
    raised as the ValueError an input or params function reports, without g2a's traceback."""
    try:
        return build()
    except G2AError as error:
        raise ValueError(str(error)) from None


def chain_of(wildcards, name=None):
    """The Chain named by the job's wildcards (`chain`, or the folder of an eval CSV; default: ours)."""
    if name is None:
        name = wildcards.get("chain") or Chain.name_of_eval_dir(wildcards.get("eval_dir", ""))
    return planned(lambda: Chain.from_config(dataset_spec(config, wildcards.dataset), RESULTS, config, name))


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
    # your own data: the frame lists' CSVs (of the one list a prepare job makes), so an edited list reruns it
    list_name = getattr(wildcards, "frame_list", None)
    # a missing list stops here: as a missing input it would rerun prepare, deleting the finished store
    return [str(path) for path in planned(lambda: frame_list_csvs(dataset_spec(config, wildcards.dataset), list_name))]


def frame_store_params(wildcards):
    """What a `prepare` job's frame store is made from (g2a.workflow.prepare_params); a bad row or a missing file
    of your own data stops the planning here, naming it, before any finished store could be deleted."""
    return planned(lambda: prepare_params(dataset_spec(config, wildcards.dataset), wildcards.frame_list))


def raw_data_files(wildcards):
    """The stamps of every file a data set of your own lists (g2a.workflow.raw_data_stamps), for `inspect`."""
    return planned(lambda: raw_data_stamps(dataset_spec(config, wildcards.dataset)))


def weights_file(wildcards):
    """model.weights_file, an input of every training job (a new file at the same path retrains)."""
    path = (config.get("model") or {}).get("weights_file")
    return [path] if path else []


def train_hyperparameters(wildcards, i):
    """Stage i's settings and model as one param (g2a.workflow.training_params)."""
    return training_params(chain_of(wildcards).settings(config, i), config.get("model", {}))


def warm_start(wildcards, i):
    """Stage i starts from N_{i-1}'s weights (train.init: warm)."""
    return i >= 2 and chain_of(wildcards).settings(config, i).get("init", "scratch") == "warm"


def labelled_args(wildcards, input, i):
    c = chain_of(wildcards)
    return " ".join(f"--labelled {store}" + (f"={shard}" if shard else "") for store, shard in c.psi(i))


def replica_chain(wildcards):
    """The chain of a baseline's seed folder ({replica}: '' or 'seeds/<s>/')."""
    return chain_of(wildcards, Chain.name_of_eval_dir(wildcards.replica))


def producer_args(made_by):
    """--producer SHARD=CHECKPOINT for each label shard: the trainer refuses a shard another checkpoint made."""
    return " ".join(f"--producer {shard}={checkpoint}" for shard, checkpoint in made_by)


def baselines_of(wildcards):
    """The Baselines of a job's seed folder and height folder ({upto}: '' or 'upto<i>/', {bdir}: with baselines/)."""
    upto = wildcards.get("upto") or wildcards.get("bdir", "").removeprefix("baselines/")
    return planned(lambda: Baselines.of_dirs(dataset_spec(config, wildcards.dataset), RESULTS, config,
                                             wildcards.replica, upto))


def flight_height_index(wildcards):
    """Stage index k of the height a Pseudo-Labeling shard labels (2..n)."""
    k = int(wildcards.k)
    replica_chain(wildcards).height(k)
    return k


def paper_plan(wildcards):
    """The paper target's plan of the data set: which runs each table reads (g2a.workflow.PaperPlan)."""
    return planned(lambda: PaperPlan(dataset_spec(config, wildcards.dataset), RESULTS, config))


def pair_args(flag, pairs):
    """`FLAG 'KEY=VALUE'` shell arguments, one per (key, value), each quoted for the shell."""
    return " ".join(f"{flag} {shlex.quote(f'{key}={value}')}" for key, value in pairs)


def run_args(runs, flag="--run"):
    """`--run NAME=CSV,CSV` arguments of (name, paths) rows (or another flag's)."""
    return pair_args(flag, ((name, ",".join(str(p) for p in paths)) for name, paths in runs))


def claim_args(plan):
    """`--interval`, `--without`, `--against` and `--paper` arguments of the claims (g2a.workflow.PaperPlan)."""
    sampling, without, against = plan.claim_ablations()
    numbers = ((key, f"{value:g}") for key, value in plan.claim_numbers().items())
    parts = [pair_args("--interval", sampling.items()), pair_args("--without", without.items()),
             pair_args("--paper", numbers)]
    # --against only where there is one: the rule's params (and so its reruns) stay as they were without
    return " ".join(parts + ([pair_args("--against", against.items())] if against else []))


def run_inputs(runs):
    return [str(p) for _, paths in runs for p in paths]


def no_such_stage(wildcards):
    """Input of a target that names no stage of the chain (eval_N0.csv; eval_N11.csv of 10 heights; eval_N03.csv),
    which raises the error naming the stages there are, in place of Snakemake's MissingRuleException."""
    chain, stage = chain_of(wildcards), int(wildcards.stage)
    chain.height(stage)  # raises where the chain has no such stage
    raise ValueError(f"stage numbers have no leading zero, so eval_N{wildcards.stage}.csv names no stage. "
                     f"Fix: ask for eval_N{stage}.csv")
