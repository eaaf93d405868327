"""Load and validate a g2a config (YAML) against the JSON schema shipped in the package."""

from __future__ import annotations

import functools
import json
import os
import re
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from g2a.data.spec import DatasetSpec, dataset_from_config
from g2a.errors import ConfigError

SCHEMA_PATH = Path(__file__).resolve().parent / "schemas" / "config.schema.json"
DEFAULT_CONFIG = Path("config/config.yaml")
# set by the Snakefile for every job's shell (workflow/rules/common.smk)
EFFECTIVE_CONFIG_ENV, CONFIG_SNAPSHOT_ENV = "G2A_EFFECTIVE_CONFIG", "G2A_CONFIG_SNAPSHOT"
# encoders accepted without importing smp/timm (slow): the shipped configs' and the README's; any other
# name is looked up in smp and timm (tests check that every name here is known to both checks)
COMMON_ENCODERS = frozenset({"tu-mobilenetv3_small_100", "resnet18", "resnet34", "resnet50", "resnet101"})


@functools.cache
def schema() -> dict[str, Any]:
    """The config's JSON schema."""
    return json.loads(SCHEMA_PATH.read_text())


def schema_default(*keys: str) -> Any:
    """The schema's `default` of the config key `keys` (e.g. "eval", "batch_size"): the one place it is set."""
    node = schema()
    for key in keys:
        node = node["properties"][key]
    return node["default"]


def default_threads() -> dict[str, int]:
    """Each rule kind's threads when `threads:` leaves it out (the schema's defaults)."""
    return {kind: entry["default"] for kind, entry in schema()["properties"]["threads"]["properties"].items()}


def normalize_stage_keys(config: dict[str, Any], source: str | Path = "config") -> None:
    """Key `stages:` by the stage number as text, as every reader looks it up (YAML reads an unquoted `1:` as
    a number); a stage given both ways with different settings is refused, since which one was meant to win
    is not known (Snakemake merges config files key by key, and `1` and `"1"` are two keys to it)."""
    stages = config.get("stages")
    if not isinstance(stages, dict):
        return
    keyed: dict[Any, Any] = {}
    for key, entry in stages.items():
        name = str(key) if isinstance(key, int) and not isinstance(key, bool) else key
        if name in keyed and keyed[name] != entry:
            raise ConfigError(
                f"invalid config key stages.{name}: stage {name} is given twice, as the text \"{name}\" and as the "
                f"number {name} (written unquoted), with different settings ({keyed[name]} / {entry})",
                path=source, fix=f'write the key as "{name}": (quoted, as config/config.yaml does) in every file')
        keyed[name] = entry
    config["stages"] = keyed


def validate(config: dict[str, Any], source: str | Path = "config") -> dict[str, Any]:
    """Raise ConfigError naming the first offending key, else return the config with defaults filled."""
    normalize_stage_keys(config, source)
    validator = jsonschema.Draft202012Validator(schema())
    errors = sorted(validator.iter_errors(config), key=lambda e: list(e.absolute_path))
    if errors:
        error = min(errors, key=lambda e: len(e.absolute_path) == 0)
        key = ".".join(str(p) for p in error.absolute_path) or "(top level)"
        raise ConfigError(f"invalid config key {key}: {error.message}", path=source,
                          fix="correct that key (the schema is g2a/schemas/config.schema.json)")
    check_config(config, source)
    config.setdefault("results", "results")
    config.setdefault("device", "auto")
    return config


def check_config(config: dict[str, Any], source: str | Path = "config") -> None:
    """What the schema cannot say: ConfigError naming the key, before any stage runs.

    Every data set must describe a valid chain (heights strictly increasing from the ground view, one
    colour per class, ...), `default_datasets` must name configured data sets, and `model.encoder` must be
    an encoder smp or timm knows (checked offline).
    """
    datasets = config.get("datasets", {})
    for name, entry in datasets.items():
        try:
            spec = dataset_from_config(name, entry)
            spec.frame_lists()  # two lists of one store name are refused here
        except ConfigError as error:
            raise ConfigError(error.message, path=source, fix=error.fix) from None
        if spec.test is None and all(h.eval is None for h in spec.heights):
            raise ConfigError(f"invalid config key datasets.{name}: no labelled frames to evaluate on (every height "
                              "has eval: null and there is no test list), so no model of it can be scored",
                              path=source, fix="give at least one flight height a labelled eval list, or a test list")
        if "synth" in entry and Path(entry["root"]) != Path("data") / name:  # the synth rule writes data/<name>/
            raise ConfigError(f"invalid config key datasets.{name}.root: a synthetic data set is generated into "
                              f"data/{name}, not {entry['root']}", path=source,
                              fix=f"set root: data/{name} (or drop the synth: block for data of your own)")
        if "synth" in entry:
            from g2a.synth import SynthOptions

            try:
                SynthOptions.from_config(entry["synth"] or {}).check_renders(spec)
            except ConfigError as error:
                raise ConfigError(f"invalid config key {error.message}", path=source, fix=error.fix) from None
    for k, name in enumerate(config.get("default_datasets", [])):
        if name not in datasets:
            raise ConfigError(
                f"invalid config key default_datasets[{k}]: no data set {name!r} under `datasets:` "
                f"(known: {', '.join(sorted(datasets))})", path=source,
                fix="add the data set under `datasets:` or remove it from default_datasets",
            )
    check_stage_keys(config, source)
    check_train_sections(config, source)
    encoder = (config.get("model") or {}).get("encoder")
    if encoder is not None:
        check_encoder(encoder, source)


def most_stages(config: dict[str, Any]) -> int:
    """The longest chain of the config's data sets: its number of heights (the workflow's stage rules)."""
    return max((len(entry.get("heights") or []) for entry in (config.get("datasets") or {}).values()), default=0)


def check_stage_keys(config: dict[str, Any], source: str | Path = "config") -> None:
    """Every `stages.<i>` names a stage some data set has (1 = N_1, the ground stage), written as the rules
    look it up (no leading zero), so that no override is silently never applied."""
    most = most_stages(config)
    for key in config.get("stages") or {}:
        text = str(key)
        if not text.isdigit() or text != str(int(text)) or not 1 <= int(text) <= most:
            raise ConfigError(
                f"invalid config key stages.{text}: stages are numbered 1 (N_1, trained on the ground labels) to "
                f"{most} (the most heights of a data set here), so this override would apply to no stage",
                path=source, fix=f"key it by a stage number from 1 to {most}, with no leading zero",
            )


def default_datasets(config: dict[str, Any]) -> list[str]:
    """The data sets `snakemake all` builds: `default_datasets`, else synth if configured, else every one."""
    if "default_datasets" in config:
        return list(config["default_datasets"])
    datasets = config.get("datasets", {})
    return ["synth"] if "synth" in datasets else list(datasets)


def check_train_sections(config: dict[str, Any], source: str | Path = "config") -> None:
    """Build the StageSettings of every train-shaped section as a job would (`effective_train_sections`), so
    that each settings check (g2a.train.settings) runs before any job and its error names the section's key."""
    from g2a.train.settings import stage_settings

    if fixed := fixed_settings(config):
        key, why = fixed[0]
        raise ConfigError(f"invalid config key {key}: {why}", path=source, fix=f"remove {key}")
    for key, where, settings in effective_train_sections(config):
        try:
            stage_settings(settings)
        except ConfigError as error:
            message = re.sub(r"\btrain\.", f"{key}.", error.message)
            raise ConfigError(f"invalid config: {message}{where}", path=source, fix=error.fix) from None
    if unread := unread_settings(config):
        key, why = unread[0]
        raise ConfigError(f"invalid config key {key}: {why}, and no stage it applies to has one, so it would "
                          "change nothing", path=source, fix=f"remove {key}, or give the section what reads it")


# who reads each setting a stage may leave unread (g2a.train.settings.StageSettings.decisive_dict)
_READ_BY = {"batch_unlabelled": "only a stage with an unlabelled loss reads it",
            "confidence": "only ClassMix reads it (pseudo-labels have pseudolabel.confidence)",
            "ema_decay": "only an EMA teacher reads it (ClassMix's, or MixView's with mixview_teacher: ema)",
            "mixview_teacher": "only MixView reads it"}


def unread_settings(config: dict[str, Any]) -> list[tuple[str, str]]:
    """(key, why) of each setting a section of its own gives (`stages.<i>`, `baselines.<method>`, a variant's or
    ablation's `train`) that no stage it applies to reads: stage i of the chain and of every variant and
    ablation, each stage of a variant or ablation, the baseline. `train:` and `baselines.train` are shared
    defaults, never refused."""
    from g2a.train.settings import stage_settings
    from g2a.workflow import baseline_settings_dict, stage_settings_dict

    def read(builds: list[dict[str, Any]]) -> set[str]:
        return set().union(*(stage_settings(settings).decisive_dict() for settings in builds))

    stages = {str(i): entry or {} for i, entry in (config.get("stages") or {}).items()}
    chains = [((config.get(group) or {}).get(name) or {}).get("train") or {}
              for group in ("variants", "ablations") for name in config.get(group) or {}]
    later = sorted({2, *(int(i) for i in stages if int(i) > 2)})
    sections = [(f"stages.{i}", given, [stage_settings_dict(config, int(i))] + (
                 [{**stage_settings_dict(config, int(i)), **train} for train in chains] if int(i) > 1 else []))
                for i, given in stages.items()]
    sections += [(f"{group}.{name}.train", train, [{**stage_settings_dict(config, i), **train} for i in later])
                 for group in ("variants", "ablations") for name, entry in (config.get(group) or {}).items()
                 if (train := (entry or {}).get("train") or {})]
    baselines = config.get("baselines") or {}
    sections += [(f"baselines.{method}", given, [baseline_settings_dict(config, method)])
                 for method, given in baselines.items() if method != "train" and given]
    return [(f"{key}.{setting}", _READ_BY[setting]) for key, given, builds in sections
            for setting in sorted(set(given) & set(_READ_BY) - read(builds))]


def fixed_settings(config: dict[str, Any]) -> list[tuple[str, str]]:
    """(key, why) of every setting the config gives where the method fixes it, so it would do nothing (or, for a
    baseline's warm start, fail in its job): N_1's loss and start, a baseline's loss and start, and a seed
    anywhere but in `train:`."""
    fixed = [(f"stages.1.{key}", f"N_1 (Ground-only) trains {what}")
             for key, what in (("unlabelled_loss", "supervised, on height 1's labels alone"), ("init", "from scratch"))
             if key in ((config.get("stages") or {}).get("1") or {})]
    from g2a.workflow import BASELINES

    baselines = config.get("baselines") or {}
    for section in ("train", *(method for method in BASELINES if method != "ground_only")):
        given = baselines.get(section) or {}
        if "unlabelled_loss" in given:
            fixed.append((f"baselines.{section}.unlabelled_loss", "each baseline's method fixes its loss"))
        if given.get("init", "scratch") != "scratch":
            fixed.append((f"baselines.{section}.init", "the baselines train from scratch, as in the paper"))
    seeded = [f"stages.{i}" for i, entry in (config.get("stages") or {}).items() if "seed" in (entry or {})]
    seeded += [f"baselines.{section}" for section, entry in baselines.items() if "seed" in (entry or {})]
    seeded += [f"{group}.{name}.train" for group in ("variants", "ablations")
               for name, entry in (config.get(group) or {}).items() if "seed" in ((entry or {}).get("train") or {})]
    fixed += [(f"{key}.seed", "the seed is train.seed alone (paper.seeds and paper.ablation_seeds give the other "
                              "seeds' copies), so a section's own would apply to the main seed's copy only")
              for key in seeded]
    return fixed


def effective_train_sections(config: dict[str, Any]) -> list[tuple[str, str, dict[str, Any]]]:
    """(key, where, the settings a job trains with) for every train-shaped part of the config: `train` as
    stage 2, `stages.<i>` as stage i, `baselines.train` and `baselines.<method>` as that baseline, and a
    variant's or ablation's `train` at stage 2 and at every later stage `stages:` overrides (`where` names it)."""
    from g2a.workflow import BASELINES, baseline_settings_dict, stage_settings_dict

    stages = sorted(int(i) for i in config.get("stages") or {})
    effective = [("train", "", stage_settings_dict(config, 2))]
    effective += [(f"stages.{i}", "", stage_settings_dict(config, i)) for i in stages]
    baselines = config.get("baselines") or {}
    for method in BASELINES:
        shared = {key: value for key, value in baselines.items() if key != method}
        effective.append(("baselines.train", "", baseline_settings_dict({**config, "baselines": shared}, method)))
        if method in baselines:
            effective.append((f"baselines.{method}", "", baseline_settings_dict(config, method)))
    for group in ("variants", "ablations"):
        for name, entry in (config.get(group) or {}).items():
            if train := (entry or {}).get("train") or {}:
                effective += [(f"{group}.{name}.train", "" if i == 2 else f" (at stage {i}, with stages.{i})",
                               {**stage_settings_dict(config, i), **train})
                              for i in sorted({2, *(i for i in stages if i > 2)})]
    return effective


def check_encoder(encoder: str, source: str | Path = "config") -> None:
    """ConfigError (key model.encoder) unless smp or timm has an encoder of this name; no network needed."""
    if encoder in COMMON_ENCODERS:
        return
    from g2a.models.build import _check_encoder  # imports torch, smp and timm: only for uncommon names

    try:
        _check_encoder(encoder)
    except ConfigError as error:
        raise ConfigError(error.message, path=source, fix=error.fix) from None


def planned_config(path: Path) -> Path:
    """The file to read for config `path`: inside a workflow job, where `path` is the workflow's effective
    config ($G2A_EFFECTIVE_CONFIG), the snapshot its run was planned with ($G2A_CONFIG_SNAPSHOT; the effective
    file may have been rewritten since by another invocation in the folder, a dry run with other settings)."""
    effective, snapshot = os.environ.get(EFFECTIVE_CONFIG_ENV), os.environ.get(CONFIG_SNAPSHOT_ENV)
    if not effective or not snapshot or not path.is_file() or path.resolve() != Path(effective).resolve():
        return path
    if not Path(snapshot).is_file():
        raise ConfigError(f"the snapshot {snapshot} of the config this workflow run was planned with is gone",
                          path=path, fix="rerun snakemake: it writes the snapshot again (finished outputs stay)")
    return Path(snapshot)


def load_config(path: str | Path = DEFAULT_CONFIG) -> dict[str, Any]:
    """Read and validate a YAML config file (in a workflow job: its run's snapshot, `planned_config`)."""
    path = planned_config(Path(path))
    if not path.is_file():
        raise ConfigError("config file not found", path=path, fix="pass --config PATH (default: config/config.yaml)")
    try:
        config = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        where = getattr(error, "problem_mark", None)
        line = f" at line {where.line + 1}, column {where.column + 1}" if where is not None else ""
        words = [getattr(error, key, None) for key in ("context", "problem")]
        problem = " ".join(w for w in words if w) or " ".join(str(error).split())  # one line either way
        raise ConfigError(f"not valid YAML{line}: {problem}", path=path,
                          fix="fix the YAML there (config/config.yaml shows the layout)") from None
    if not isinstance(config, dict):
        raise ConfigError("the config must be a mapping of keys (datasets:, train:, ...)", path=path,
                          fix="start from config/config.yaml, or an overlay of its keys")
    return validate(config, path)


def dataset_spec(config: dict[str, Any], name: str, base_dir: str | Path = ".") -> DatasetSpec:
    """The DatasetSpec of data set `name` in a validated config."""
    datasets = config["datasets"]
    if name not in datasets:
        raise ConfigError(
            f"no data set {name!r} in the config (known: {', '.join(sorted(datasets))})",
            fix="add it under `datasets:`, give the config file that has it (`g2a ... --config mine.yaml`), or "
                "pick a known one",
        )
    return dataset_from_config(name, datasets[name], base_dir=base_dir)
