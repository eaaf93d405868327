"""`g2a train`: one stage N_i (hashed with the training rules)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from g2a.commands.runtime import add_runtime, runtime
from g2a.errors import ConfigError

if TYPE_CHECKING:
    import torch

    from g2a.commands.common import AddConfig
    from g2a.distributed import World
    from g2a.train.settings import ModelSettings, StageSettings


def register_train(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("train", help="train one stage N_i on labelled frames (Ψ_i) and unlabelled frames (U_i)")
    add_config(p)
    p.add_argument("--stage", required=True, help="stage name recorded in the checkpoint, e.g. N3 or ground_only")
    p.add_argument("--index", type=int, help="stage index i: applies the config's stages.<i> overrides")
    p.add_argument("--labelled", action="append", default=[], metavar="STORE[=SHARD]",
                   help="frames with ground truth (STORE) or pseudo-labels (STORE=SHARD); repeatable")
    p.add_argument("--unlabelled", action="append", default=[], metavar="STORE",
                   help="unlabelled frames for MixView / ClassMix; repeatable")
    p.add_argument("--producer", action="append", default=[], metavar="SHARD=CHECKPOINT",
                   help="the checkpoint that must have made a --labelled shard (refused otherwise); repeatable")
    p.add_argument("--init", help="checkpoint to start from (with train.init: warm)")
    p.add_argument("--settings", default="{}", help="JSON overrides of the train settings (applied last)")
    p.add_argument("--out", required=True, help="checkpoint to write")
    p.add_argument("--curve", help="training-curve CSV (default: beside --out, N2.pt -> N2.curve.csv)")
    p.add_argument("--state", help="resumable state file (default: beside --out, N2.pt -> .N2.pt.state); one "
                                   "this run cannot resume is moved to <state>.previous (.previous.2, ...)")
    add_runtime(p, "train")
    p.set_defaults(func=run_train)


def run_train(args: argparse.Namespace) -> int:
    from g2a import distributed
    from g2a.config import load_config
    from g2a.train.settings import model_settings, stage_settings
    from g2a.workflow import stage_settings_dict

    config = load_config(args.config)
    base = dict(config.get("train", {})) if args.index is None else stage_settings_dict(config, args.index)
    settings = stage_settings(base, **_settings_json(args.settings))
    if args.init and settings.init != "warm":  # the weights would not be loaded, yet recorded as an input
        raise ConfigError(f"--init {args.init} is given, but train.init is {settings.init!r}: the stage starts "
                          "from new weights", fix="set train.init: warm (in --settings) or leave out --init")
    world = distributed.World.from_env()  # under torchrun: this process's rank
    device = distributed.setup(world, runtime(args, config, world.size))
    _train(args, config, settings, model_settings(config.get("model")), device, world)
    # not in a `finally`: after an error the other ranks may wait in a collective; torchrun stops them
    distributed.shutdown(world)
    return 0


def _settings_json(text: str) -> dict[str, Any]:
    """--settings: a JSON object of train settings."""
    try:
        settings = json.loads(text)
    except json.JSONDecodeError as error:
        raise ConfigError(f"--settings is not JSON ({error})",
                          fix='pass an object, e.g. --settings \'{"lr": 0.01}\'') from None
    if not isinstance(settings, dict):
        raise ConfigError(f"--settings is {type(settings).__name__} JSON, not an object",
                          fix='pass an object, e.g. --settings \'{"lr": 0.01}\'')
    return settings


def _check_same_network(provenance: dict[str, Any], model: ModelSettings, path: str) -> None:
    """StaleInputError unless the checkpoint to start from has the network `model:` builds (its weights load)."""
    from g2a.errors import StaleInputError

    trained = json.loads(provenance.get("config_json", "{}")).get("model", {})
    keys = ("encoder", "output_stride", "decoder_channels")
    differ = [f"{key} {trained[key]!r} (model: {getattr(model, key)!r})" for key in keys
              if key in trained and trained[key] != getattr(model, key)]
    if differ:
        raise StaleInputError(f"the checkpoint to start from has another network: {', '.join(differ)}", path=path,
                              fix="retrain it with the current `model:` (snakemake does), or set `model:` to its")


def _store_classes(config: dict, dataset: str, num_classes: int, store: Path) -> list[str]:
    """The config's class names of the data set the frame stores were prepared for, checked against their
    class count before training (the checkpoint records them)."""
    from g2a.config import dataset_spec
    from g2a.errors import StaleInputError

    entry = (config.get("datasets") or {}).get(dataset)
    if entry is None:
        raise StaleInputError(f"frame store was prepared for data set {dataset!r}, which the config does not have",
                              path=store, fix="give the config that prepared it (--config), or prepare the frame "
                                              "stores again with this one (snakemake does)")
    classes = [str(c) for c in dataset_spec(config, dataset).classes]
    if len(classes) != num_classes:
        raise StaleInputError(f"frame store has {num_classes} classes, but the config's data set {dataset!r} "
                              f"lists {len(classes)}: {classes}", path=store,
                              fix="prepare the frame stores again with this config (snakemake reruns prepare when "
                                  "`classes` change), or give the config that prepared them")
    return classes


def _train(args: argparse.Namespace, config: dict, settings: StageSettings, model: ModelSettings,
           device: torch.device, world: World) -> None:
    from g2a.models import check_compatible, load_checkpoint
    from g2a.train.inputs import LabelledSource, assemble, parse_producers
    from g2a.train.stage import StageJob, train_stage

    sources = [LabelledSource.parse(s) for s in args.labelled]
    assembled = assemble(sources, [Path(s) for s in args.unlabelled], parse_producers(args.producer))
    classes = _store_classes(config, assembled.dataset, assembled.data.num_classes, sources[0].store)
    init_state = None
    from g2a.io import sha256_file

    if model.weights_file and Path(model.weights_file).is_file():  # an input (a missing one is build's error)
        assembled.inputs[str(model.weights_file)] = sha256_file(model.weights_file)
    if args.init:
        init_state, init_provenance = load_checkpoint(Path(args.init))
        check_compatible(init_provenance, num_classes=assembled.data.num_classes, dataset=assembled.dataset,
                         classes=classes, path=args.init)
        _check_same_network(init_provenance, model, args.init)
        assembled.inputs[str(args.init)] = sha256_file(args.init)
    out = Path(args.out)
    job = StageJob(
        checkpoint=out,
        curve=Path(args.curve) if args.curve else out.with_suffix(".curve.csv"),
        state=Path(args.state) if args.state else out.parent / f".{out.name}.state",
        provenance={"stage": args.stage, "dataset": assembled.dataset, "num_classes": assembled.data.num_classes,
                    "classes": classes, "inputs": assembled.inputs},
        init_state=init_state,
        init_path=Path(args.init) if args.init else None,
        progress=not args.no_progress,
    )
    train_stage(assembled.data, settings, model, job, device, world)
    if world.is_main:
        print(f"wrote {job.checkpoint} and {job.curve}")
