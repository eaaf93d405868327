"""Subcommands of the `g2a` CLI: thin argument parsing around functions of the package."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from g2a.errors import ConfigError, G2AError

if TYPE_CHECKING:
    import torch

    from g2a.distributed import World
    from g2a.train.settings import ModelSettings, StageSettings

AddConfig = Callable[[argparse.ArgumentParser], None]


def _spec(args: argparse.Namespace):
    from g2a.config import dataset_spec, load_config

    return dataset_spec(load_config(args.config), args.dataset)


# --- synth ---------------------------------------------------------------------------------------------
def register_synth(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("synth", help="generate the synthetic AirSim-like street in the AirSim-Drone layout")
    add_config(p)
    p.add_argument("--dataset", default="synth", help="config data set to generate (default: %(default)s)")
    p.add_argument("--root", help="output folder (default: the data set's root; needed for a data set without a "
                                  "synth: block, whose root is for data of its own)")
    p.add_argument("--seed", type=int, help="override synth.seed")
    p.add_argument("--frames", type=int, help="override synth.frames_per_height")
    p.add_argument("--test-frames", type=int, help="override synth.test_frames")
    p.add_argument("--workers", type=int, help="override synth.workers (processes, one sequence each)")
    p.add_argument("--force", action="store_true", help="replace an existing data set at the root")
    p.set_defaults(func=run_synth)


def run_synth(args: argparse.Namespace) -> int:
    from g2a.synth import SynthOptions, generate

    spec = _spec(args)
    if "synth" not in spec.extra and not args.root:  # its root holds real data (or will): not ours to replace
        raise ConfigError(f"data set {spec.name!r} has no synth: block, so its root {spec.root} is for data of its "
                          "own, not for the generator", fix="generate a data set with a synth: block (the default: "
                          "--dataset synth), or give --root for a folder of its own")
    options = SynthOptions.from_config(spec.extra.get("synth", {}))
    overrides = {"seed": args.seed, "frames_per_height": args.frames, "test_frames": args.test_frames,
                 "workers": args.workers}
    options = options.replace(**{k: v for k, v in overrides.items() if v is not None})
    options.check_renders(spec)  # --test-frames 0 as the config's check refuses test_frames: 0
    root = Path(args.root) if args.root else spec.root
    summary = generate(root, spec, options, force=args.force)
    print(json.dumps(summary, indent=2))
    return 0


# --- prepare -------------------------------------------------------------------------------------------
def register_prepare(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("prepare", help="decode, resize and store frame lists as HDF5 frame stores")
    add_config(p)
    p.add_argument("--dataset", required=True, help="config data set")
    p.add_argument("--list", dest="lists", action="append", metavar="NAME",
                   help="frame list to prepare (repeatable; default: every list of the data set)")
    p.add_argument("--out", required=True, help="output folder of the stores (<out>/<list>.h5)")
    p.set_defaults(func=run_prepare)


def run_prepare(args: argparse.Namespace) -> int:
    from g2a.data.prepare import prepare_list

    spec = _spec(args)
    names = args.lists or [fl.name for fl in spec.frame_lists()]
    for name in names:
        path = prepare_list(spec, spec.frame_list(name), Path(args.out) / f"{name}.h5")
        print(f"wrote {path}")
    return 0


# --- inspect -------------------------------------------------------------------------------------------
def register_inspect(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("inspect", help="frame counts, class shares per height and a montage PNG")
    add_config(p)
    p.add_argument("dataset", help="config data set")
    p.add_argument("--montage", help="montage PNG path (default: results/<dataset>/inspect/montage.png)")
    p.add_argument("--json", dest="json_path", help="also write the summary as JSON here")
    p.set_defaults(func=run_inspect)


def run_inspect(args: argparse.Namespace) -> int:
    from g2a.config import load_config
    from g2a.data.inspect import format_report, inspect_dataset

    config = load_config(args.config)
    spec = _spec(args)
    montage = Path(args.montage) if args.montage else Path(config["results"]) / spec.name / "inspect" / "montage.png"
    report = inspect_dataset(spec, montage)
    print(format_report(report))
    if args.json_path:
        from g2a.io import atomic_path

        with atomic_path(args.json_path) as tmp:
            tmp.write_text(json.dumps(report, indent=2))
    return 0


# --- shared by the training-side stages ---------------------------------------------------------------
def _add_runtime(parser: argparse.ArgumentParser, kind: str) -> None:
    """--threads (default: the schema's threads.<kind>, as the workflow's rule of that kind), --device and
    --no-progress."""
    parser.add_argument("--threads", type=int, help=f"torch CPU threads (= the job's cores; under torchrun shared by "
                                                    f"the processes; default: the schema's threads.{kind})")
    parser.set_defaults(threads_kind=kind)
    parser.add_argument("--device", help="auto, cpu, cuda or cuda:N (default: the config's device)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def _runtime(args: argparse.Namespace, config: dict, processes: int = 1):
    """Set the thread count (the job's threads shared by its `processes`) and resolve the device."""
    from g2a.config import default_threads
    from g2a.device import resolve_device, set_threads

    threads = args.threads if args.threads is not None else default_threads()[args.threads_kind]
    set_threads(max(1, threads // processes))
    return resolve_device(args.device or config.get("device", "auto"))


# --- train ---------------------------------------------------------------------------------------------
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
    _add_runtime(p, "train")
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
    device = distributed.setup(world, _runtime(args, config, world.size))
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


# --- pseudolabel ---------------------------------------------------------------------------------------
def _threshold(text: str) -> float | str:
    """--confidence's value: a number, or 'none' (no threshold, whatever the config says)."""
    return "none" if text.lower() == "none" else float(text)


def register_pseudolabel(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("pseudolabel", help="label frame stores with a checkpoint (X_i = N_{i-1}(U_i))")
    add_config(p)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--frames", action="append", required=True, help="frame store to label (repeatable)")
    p.add_argument("--height", type=float, action="append", required=True,
                   help="height of those frames in metres (one per --frames)")
    p.add_argument("--out", action="append", required=True, help="label shard to write (one per --frames)")
    p.add_argument("--confidence", type=_threshold,
                   help="pixels whose top softmax score is below this become ignore; 'none': no threshold "
                        "(default: pseudolabel.confidence)")
    p.add_argument("--scales", type=float, nargs="+", metavar="FACTOR",
                   help="label with the softmax averaged over the frame rescaled by each factor "
                        "(default: pseudolabel.scales, [1.0])")
    p.add_argument("--hflip", action=argparse.BooleanOptionalAction, default=None,
                   help="also average over the mirrored frame (default: pseudolabel.hflip, off)")
    _add_runtime(p, "pseudolabel")
    p.set_defaults(func=run_pseudolabel)


def run_pseudolabel(args: argparse.Namespace) -> int:
    from g2a.config import load_config, schema_default
    from g2a.errors import G2AError
    from g2a.pseudolabel import pseudolabel

    if not len(args.frames) == len(args.height) == len(args.out):
        raise G2AError("give one --height and one --out for each --frames",
                       fix="repeat the three together, e.g. --frames X3.h5 --height 3 --out X3_by_N2.h5")
    config = load_config(args.config)
    options = config.get("pseudolabel", {})
    confidence = args.confidence if args.confidence is not None else options.get("confidence")
    confidence = None if confidence == "none" else confidence
    scales = args.scales if args.scales is not None else options.get("scales", [1.0])
    hflip = args.hflip if args.hflip is not None else bool(options.get("hflip", False))
    device = _runtime(args, config)
    for frames, height, out in zip(args.frames, args.height, args.out, strict=True):
        written = pseudolabel(Path(args.checkpoint), Path(frames), Path(out), height=height, device=device,
                              batch_size=options.get("batch_size", schema_default("pseudolabel", "batch_size")),
                              confidence=confidence,
                              amp=options.get("amp"), scales=scales, hflip=hflip, progress=not args.no_progress)
        print(f"wrote {written}")
    return 0


# --- eval ----------------------------------------------------------------------------------------------
def register_eval(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("eval", help="evaluate a checkpoint on labelled frame stores -> CSV (a row per sequence)")
    add_config(p)
    p.add_argument("--checkpoint", required=True)
    p.add_argument("--target", action="append", required=True, metavar="SEQUENCE:HEIGHT:STORE",
                   help="a labelled frame store and its height ('nan' for random heights); repeatable")
    p.add_argument("--model-name", help="model column of the CSV (default: the checkpoint's stem)")
    p.add_argument("--out", required=True, help="CSV to write")
    _add_runtime(p, "eval")
    p.set_defaults(func=run_eval)


def _eval_target(text: str) -> Any:
    """--target SEQUENCE:HEIGHT:STORE as an EvalTarget."""
    from g2a.evaluate import EvalTarget

    parts = text.split(":", 2)
    try:
        if len(parts) != 3:
            raise ValueError(text)
        return EvalTarget(parts[0], float(parts[1]), Path(parts[2]))
    except ValueError:
        raise ConfigError(f"--target {text!r} is not SEQUENCE:HEIGHT:STORE",
                          fix="e.g. --target uav05:5:results/synth/frames/uav05.h5 (HEIGHT 'nan' for random "
                              "heights)") from None


def run_eval(args: argparse.Namespace) -> int:
    from g2a.config import dataset_spec, load_config, schema_default
    from g2a.device import resolve_precision
    from g2a.evaluate import evaluate, write_eval_csv

    config = load_config(args.config)
    device = _runtime(args, config)
    targets = [_eval_target(text) for text in args.target]
    checkpoint = Path(args.checkpoint)
    options = config.get("eval", {})
    precision = resolve_precision(options.get("amp"), device, key="eval.amp")
    dataset_classes = {name: dataset_spec(config, name).classes for name in config.get("datasets") or {}}
    rows = evaluate(checkpoint, targets, device=device,
                    batch_size=options.get("batch_size", schema_default("eval", "batch_size")),
                    precision=precision, progress=not args.no_progress, dataset_classes=dataset_classes)
    write_eval_csv(Path(args.out), rows, checkpoint, args.model_name or checkpoint.stem, targets, precision)
    for row in rows:
        print(f"{row['sequence']:>10}  {row['height']:>5}  mIoU {row['miou']:.4f}")
    return 0


def register_eval_shards(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("eval-shards", help="how right label shards are: their mIoU against the frames' true labels")
    add_config(p)
    p.add_argument("--dataset", required=True, help="data set of the shards (its class names head the columns)")
    p.add_argument("--shard", action="append", required=True, help="a label shard X<i>_by_N<j>.h5; repeatable")
    p.add_argument("--out", required=True, help="CSV to write: a row per shard")
    p.add_argument("--markdown", help="also write a table per height (X_i by N_(i-1) against X_i by N_i) here")
    p.set_defaults(func=run_eval_shards)


def run_eval_shards(args: argparse.Namespace) -> int:
    from g2a.evaluate import SHARD_NAME, evaluate_shard, pseudolabel_quality_table, write_shard_quality_csv
    from g2a.io import atomic_path
    from g2a.report import markdown_table

    spec = _spec(args)
    classes, shards = spec.classes, [Path(shard) for shard in args.shard]
    if args.markdown:  # the walk of a chain's labels reads the stages from the names: check them before the work
        for shard in shards:
            if not SHARD_NAME.fullmatch(shard.stem):
                raise G2AError("--markdown walks a chain's shards by their names, X<i>_by_N<j>.h5, and this one "
                               "is not named so", path=shard, fix="leave out --markdown, or give a chain's shards")
    rows = [evaluate_shard(shard, classes, spec.name) for shard in shards]
    write_shard_quality_csv(Path(args.out), rows, shards, spec.name, classes)
    for row in rows:
        print(f"{row['shard']:>12}  {row['height']:>5}  mIoU {row['miou']:.4f}  coverage {row['coverage']:.3f}")
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(markdown_table(pseudolabel_quality_table(rows)))
    return 0


# --- plot --------------------------------------------------------------------------------------------
def register_plot(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("plot", help="mIoU-vs-height plot and summary table of eval CSVs")
    p.add_argument("--eval", action="append", required=True, metavar="NAME=CSV",
                   help="a model's eval CSV; the first is the baseline of the RAI column; repeatable")
    p.add_argument("--plot", required=True, help="PNG to write")
    p.add_argument("--table", required=True, help="summary CSV to write")
    p.add_argument("--markdown", help="also write the summary as a Markdown table here")
    p.set_defaults(func=run_plot)


def run_plot(args: argparse.Namespace) -> int:
    from g2a.figures import plot_runs_vs_height
    from g2a.io import atomic_path
    from g2a.paper import Runs
    from g2a.provenance import table_provenance
    from g2a.report import markdown_table, summary_table, write_table

    evals = {}
    for text in args.eval:
        name, sep, path = text.partition("=")
        if not sep or not name or not path:
            raise G2AError(f"--eval {text!r} is not NAME=CSV", fix="name each eval CSV: --eval Ground-only=CSV")
        evals[name] = Path(path)
    table = summary_table(evals)
    provenance = table_provenance({"kind": "plot", "eval": args.eval}, list(evals.values()))
    write_table(Path(args.table), table, provenance)
    plot_runs_vs_height([Runs(name, (path,)) for name, path in evals.items()], Path(args.plot),
                        provenance=provenance)
    text = markdown_table(table)
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(text)
    print(text, end="")
    return 0


# --- provenance ----------------------------------------------------------------------------------------
def register_provenance(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("provenance", help="print what made an output, back to the raw data")
    p.add_argument("file", help="an output of g2a: a frame store, label shard, checkpoint, eval, table or curve "
                                "CSV, figure PNG or inspect summary JSON")
    p.add_argument("--verify", action="store_true",
                   help="recompute each frame store's and shard's content hash from its arrays (reads them whole) "
                        "rather than trust the hash the file records")
    p.set_defaults(func=run_provenance)


def run_provenance(args: argparse.Namespace) -> int:
    from g2a.trace import trace

    print("\n".join(trace(Path(args.file), verify=args.verify)))
    return 0


# --- archive -------------------------------------------------------------------------------------------
def register_archive(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("archive", help="keep a run's scores, job times, tables and checkpoint provenance in a "
                                       "folder laid out as results/ (for docs/make_tables.sh's G2A_RUNS)")
    p.add_argument("--results", default="results", help="the results folder (default: %(default)s)")
    p.add_argument("--to", required=True, help="archive folder; files go to TO/results/, merged with earlier runs")
    p.add_argument("--keep-archived", action="store_true",
                   help="where a file is archived with other contents (a job rerun as a dependency: another "
                        "timing or code version), keep the archived one instead of stopping")
    p.set_defaults(func=run_archive)


def run_archive(args: argparse.Namespace) -> int:
    from g2a.archive import archive_results

    summary = archive_results(Path(args.results), Path(args.to), keep_archived=args.keep_archived)
    print(json.dumps({**summary.as_dict(), "archive": str(Path(args.to) / "results")}))
    return 0


# --- readme --------------------------------------------------------------------------------------------
def register_readme(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("readme", help="refill a page's `<!-- include: FILE -->` blocks from result files")
    p.add_argument("page", help="the Markdown page, e.g. README.md")
    p.set_defaults(func=run_readme)


def run_readme(args: argparse.Namespace) -> int:
    from g2a.readme import update_page

    for path in update_page(Path(args.page)):
        print(f"{args.page}: included {path}")
    return 0


from g2a.paper_commands import register_paper  # noqa: E402  (its own module: the paper's tables and figures)

REGISTRY = [register_synth, register_prepare, register_inspect, register_pseudolabel, register_train, register_eval,
            register_eval_shards, register_plot, register_paper, register_provenance, register_archive,
            register_readme]
