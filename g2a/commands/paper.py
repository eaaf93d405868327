"""`g2a paper KIND`: one table or figure of the paper's Sec. V from eval CSVs (and, for the qualitative
figure, checkpoints and frame stores). Each writes a CSV and a Markdown table, and a PNG where it has one."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

from g2a.errors import ConfigError, G2AError

if TYPE_CHECKING:
    from g2a.commands.common import AddConfig

KINDS = ("main", "generalisation", "adaptability", "progression", "ablations", "per-class", "claims", "qualitative",
         "index")


TABLE_OUTPUTS = {"csv", "markdown", "plot"}
# the options each kind reads (all share one parser): any other given is refused rather than ignored
KIND_OPTIONS = {
    "main": {"run", "reference"} | TABLE_OUTPUTS,
    "generalisation": {"run", "reference"} | TABLE_OUTPUTS,
    "ablations": {"run", "reference"} | TABLE_OUTPUTS,
    "adaptability": {"curve"} | TABLE_OUTPUTS,
    "progression": {"stage"} | TABLE_OUTPUTS,
    "per-class": {"eval", "shares"} | TABLE_OUTPUTS,
    "claims": {"run", "ablation", "interval", "without", "against", "parts_from_config", "paper", "dataset",
               "config"} | TABLE_OUTPUTS,
    "qualitative": {"config", "model", "store", "dataset", "frames", "threads", "device", "plot"},
    "index": {"section", "markdown"},
}


# what each kind cannot do without (a table of nothing is refused before any work), and the kinds with a figure
REQUIRED = {"main": ("run",), "generalisation": ("run",), "ablations": ("run",), "adaptability": ("curve",),
            "progression": ("stage",), "per-class": ("eval", "shares"), "claims": ("run",),
            "qualitative": ("model", "store", "dataset", "plot"), "index": ("section", "markdown")}
FIGURES = {"main", "ablations", "adaptability", "progression", "qualitative"}
# options naming one file per NAME: a name given twice would keep one file while the record names both
_UNIQUE_NAMES = ("run", "ablation", "curve", "stage", "eval", "model")


def _pairs(texts: list[str], what: str) -> list[tuple[str, str]]:
    """'NAME=VALUE' arguments as (name, value), in the order given."""
    pairs = []
    for text in texts:
        name, sep, value = text.partition("=")
        if not sep or not name or not value:
            raise G2AError(f"{what} {text!r} is not NAME=VALUE",
                           fix=f"write it as {what} NAME=VALUE, as `g2a paper --help` shows")
        pairs.append((name, value))
    return pairs


def _runs(texts: list[str]):
    from g2a.paper import Runs

    return [Runs(name, tuple(Path(p) for p in value.split(","))) for name, value in _pairs(texts, "--run")]


def check_kind_needs(args: argparse.Namespace) -> None:
    """G2AError, before any work, for a kind missing an option it needs, a --plot for a kind without a figure,
    a NAME given twice, or --config to claims without --parts-from-config (which alone reads it)."""
    flags = [f"--{name.replace('_', '-')}" for name in REQUIRED[args.kind] if not getattr(args, name)]
    if flags:
        raise G2AError(f"`g2a paper {args.kind}` needs {' and '.join(flags)}", fix="see `g2a paper --help`")
    if args.plot and args.kind not in FIGURES:
        raise G2AError(f"`g2a paper {args.kind}` makes no figure", fix="leave out --plot")
    for option in _UNIQUE_NAMES:
        names = [name for name, _ in _pairs(getattr(args, option), f"--{option}")]
        if repeated := sorted({name for name in names if names.count(name) > 1}):
            raise G2AError(f"--{option} names {', '.join(map(repr, repeated))} twice", fix="give each a name of its "
                           "own (a run's seeds go in one --run NAME=CSV,CSV,...)")
    if args.kind == "claims" and not args.parts_from_config:
        if args.config != args.kind_option_defaults["config"]:
            raise G2AError("claims reads --config only with --parts-from-config",
                           fix="add --parts-from-config, or leave --config out")
        if args.dataset:
            raise G2AError("claims reads --dataset only with --parts-from-config",
                           fix="add --parts-from-config, or give the paper's numbers with --paper")


def register_paper(sub: argparse._SubParsersAction, add_config: AddConfig) -> None:
    p = sub.add_parser("paper", help="one of the paper's tables or figures (Sec. V) from eval CSVs")
    add_config(p)
    p.add_argument("kind", choices=KINDS)
    p.add_argument("--run", action="append", default=[], metavar="NAME=CSV[,CSV...]",
                   help="a method's eval CSV of its final model, one per seed (main, generalisation, ablations)")
    p.add_argument("--reference", default="Ground-only", help="the RAI's baseline among the runs")
    p.add_argument("--curve", action="append", default=[], metavar="METHOD@HEIGHT=CSV",
                   help="adaptability: the eval CSV of METHOD trained up to HEIGHT")
    p.add_argument("--stage", action="append", default=[], metavar="I=CSV", help="progression: eval CSV of N_i")
    p.add_argument("--eval", action="append", default=[], metavar="NAME=CSV", help="per-class: eval CSVs")
    p.add_argument("--shares", help="per-class: the data set's inspect summary JSON (class pixel shares)")
    p.add_argument("--ablation", action="append", default=[], metavar="NAME=CSV[,CSV...]",
                   help="claims: an ablation table's run (Ours among them: the main seed's chain)")
    p.add_argument("--interval", action="append", default=[], metavar="K=NAME",
                   help="claims: the ablation run that samples every K-th height (1=Ours)")
    p.add_argument("--without", action="append", default=[], metavar="PART=NAME",
                   help="claims: the ablation run without this part of the method (e.g. MixView=no_mixview)")
    p.add_argument("--against", action="append", default=[], metavar="NAME=OTHER",
                   help="claims: compare the --without run NAME with the ablation run OTHER, not with Ours "
                        "(e.g. scratch_no_nearest_neighbour=scratch)")
    p.add_argument("--parts-from-config", action="store_true",
                   help="claims: each --ablation's part of claim 4 (its interval, or the part it drops) and the "
                        "paper's numbers from the config's `ablations:` and `paper.claims:`, as the workflow's "
                        "claims rule has them; --interval, --without and --paper given as well win")
    p.add_argument("--paper", action="append", default=[], metavar="KEY=VALUE",
                   help="claims: a number of the paper's to compare against (ground_only_drop, rai_mean, rai_top, "
                        "from_height, pseudo_labeling_rai, classmix_rai; default: AirSim-Drone's)")
    p.add_argument("--model", action="append", default=[], metavar="NAME=CHECKPOINT", help="qualitative")
    p.add_argument("--store", action="append", default=[], metavar="LABEL=STORE", help="qualitative")
    p.add_argument("--dataset", help="qualitative: the config data set (its palette); claims with "
                   "--parts-from-config: the data set whose paper numbers are compared against (default: the "
                   "first of default_datasets, else synth, else the first data set)")
    p.add_argument("--frames", type=int, default=1, help="qualitative: frames per store (default: %(default)s)")
    p.add_argument("--section", action="append", default=[], metavar="TITLE=FILE",
                   help="index: a Markdown table or PNG of the index, in order")
    p.add_argument("--threads", type=int, help="qualitative: torch CPU threads (default: the schema's threads.eval)")
    p.add_argument("--device", help="qualitative: auto, cpu, cuda or cuda:N (default: the config's device)")
    p.add_argument("--csv", help="table to write")
    p.add_argument("--markdown", help="Markdown table to write")
    p.add_argument("--plot", help="PNG to write")
    kind_options = set().union(*KIND_OPTIONS.values())
    p.set_defaults(func=run_paper, kind_option_defaults={action.dest: action.default for action in p._actions
                                                         if action.dest in kind_options})


def check_kind_options(args: argparse.Namespace, parser_defaults: dict[str, object]) -> None:
    """G2AError for an option given to a kind that does not read it (e.g. --reference to claims)."""
    ignored = [name for name, default in parser_defaults.items()
               if name not in KIND_OPTIONS[args.kind] and getattr(args, name) != default]
    if ignored:
        flags = ", ".join(f"--{name.replace('_', '-')}" for name in ignored)
        raise G2AError(f"`g2a paper {args.kind}` does not read {flags}",
                       fix=f"leave {'it' if len(ignored) == 1 else 'them'} out (see `g2a paper --help` for what "
                           f"each kind reads)")


# the options whose values name files a kind reads: NAME=PATH (comma-separated paths for a run's seeds)
_FILE_OPTIONS = ("run", "ablation", "curve", "stage", "eval", "model", "store", "section")


def _provenance(args: argparse.Namespace) -> dict[str, str]:
    """What the kind's table or figure records: the options it read and every file they name (the config too
    where the kind reads it)."""
    from g2a.provenance import table_provenance

    options = sorted(KIND_OPTIONS[args.kind] - TABLE_OUTPUTS - (set() if _reads_config(args) else {"config"}))
    files: list[str] = []
    for option in (o for o in _FILE_OPTIONS if o in options):
        files += [path for _, value in _pairs(getattr(args, option), f"--{option}") for path in value.split(",")]
    if "shares" in options and args.shares:
        files.append(args.shares)
    if _reads_config(args):
        from g2a.config import planned_config

        files.append(str(planned_config(Path(args.config))))  # the file read: in a workflow job, its snapshot
    sources = ("tables", "eval") if args.kind == "qualitative" else ("tables",)  # as its rule's code params
    return table_provenance({"kind": args.kind, **{o: getattr(args, o) for o in options}}, files, sources)


def _reads_config(args: argparse.Namespace) -> bool:
    return args.kind == "qualitative" or (args.kind == "claims" and args.parts_from_config)


def run_paper(args: argparse.Namespace) -> int:
    from g2a.io import atomic_path
    from g2a.report import markdown_table, write_table

    check_kind_options(args, args.kind_option_defaults)
    check_kind_needs(args)
    if args.kind == "qualitative":
        return _qualitative(args, _provenance(args))
    if args.kind == "index":
        return _index(args)
    table, plot = _TABLES[args.kind](args)
    assert (plot is not None) == (args.kind in FIGURES), f"FIGURES is wrong about {args.kind}"
    provenance = _provenance(args)
    if args.csv:
        write_table(Path(args.csv), table, provenance)
    text = markdown_table(table)
    if args.markdown:
        with atomic_path(args.markdown) as tmp:
            tmp.write_text(text)
    if args.plot and plot is not None:  # a kind without a figure was refused --plot before any work
        plot(Path(args.plot), provenance)
    print(text, end="")
    return 0


def _main(args: argparse.Namespace):
    from g2a.figures import plot_runs_vs_height
    from g2a.paper import gap_closed, main_table

    runs = _runs(args.run)
    table = main_table(runs, args.reference)
    if any(r["method"] == "Oracle" for r in table):
        for row in table:
            row["oracle_gap_closed"] = gap_closed(table, str(row["method"]), args.reference)
    return table, lambda out, provenance: plot_runs_vs_height(runs, out, provenance=provenance)


def _generalisation(args: argparse.Namespace):
    from g2a.paper import generalisation_table

    return generalisation_table(_runs(args.run), args.reference), None


def _ablations(args: argparse.Namespace):
    from g2a.figures import plot_runs_vs_height
    from g2a.paper import ablation_table

    runs = _runs(args.run)
    return ablation_table(runs, args.reference), lambda out, provenance: plot_runs_vs_height(
        runs, out, "ablations", provenance)


def _adaptability(args: argparse.Namespace):
    from g2a.figures import plot_adaptability
    from g2a.paper import adaptability_table

    curves: dict[str, dict[float, Path]] = {}
    for key, path in _pairs(args.curve, "--curve"):
        method, sep, height = key.rpartition("@")
        try:
            if not sep or not method:
                raise ValueError(key)
            curves.setdefault(method, {})[float(height)] = Path(path)
        except ValueError:
            raise G2AError(f"--curve {key}={path} is not METHOD@HEIGHT=CSV",
                           fix="give e.g. --curve Ours@6=results/synth/eval_N6.csv (HEIGHT in metres)") from None
    table = adaptability_table(curves)
    return table, lambda out, provenance: plot_adaptability(table, out, provenance)


def _progression(args: argparse.Namespace):
    from g2a.figures import plot_progression
    from g2a.paper import progression_table, read_scores

    try:
        stages = {int(i): Path(p) for i, p in _pairs(args.stage, "--stage")}
    except ValueError:
        raise G2AError("--stage I=CSV needs a whole number I (the stage N_I)", fix="e.g. --stage 3=eval_N3.csv") \
            from None
    table = progression_table(stages)
    scores = read_scores([stages[max(stages)]])
    heights = dict(zip(scores.sequences, scores.heights, strict=True))
    return table, lambda out, provenance: plot_progression(table, heights, out, provenance)


def _per_class(args: argparse.Namespace):
    from g2a.paper import per_class_table

    try:
        summary = json.loads(Path(args.shares).read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise G2AError(f"not a readable JSON summary ({error})", path=args.shares,
                       fix="give results/<dataset>/inspect/summary.json (g2a inspect --json)") from None
    evals = {name: Path(p) for name, p in _pairs(args.eval, "--eval")}
    try:
        return per_class_table(evals, summary), None
    except ConfigError as error:
        raise G2AError(error.message, path=args.shares, fix=error.fix) from None


def _claims(args: argparse.Namespace):
    import dataclasses

    from g2a.claims import PaperNumbers, claims_table

    fields = {f.name for f in dataclasses.fields(PaperNumbers)}
    sampling, without, against, numbers = _config_parts(args) if args.parts_from_config else ({}, {}, {}, {})
    for key, value in _pairs(args.paper, "--paper"):
        if key not in fields:
            raise G2AError(f"--paper {key}: not a paper number", fix=f"use one of {', '.join(sorted(fields))}")
        try:
            numbers[key] = float(value)
        except ValueError:
            raise G2AError(f"--paper {key}={value}: not a number",
                           fix=f"give a number, e.g. --paper {key}=0.5") from None
    try:
        sampling |= {int(k): name for k, name in _pairs(args.interval, "--interval")}
    except ValueError:
        raise G2AError("--interval K=NAME needs a whole number K", fix="give e.g. --interval 2=interval2") from None
    without |= dict(_pairs(args.without, "--without"))
    against |= dict(_pairs(args.against, "--against"))
    return claims_table(_runs(args.run), _runs(args.ablation), sampling, without, PaperNumbers(**numbers),
                        against), None


def _config_parts(args: argparse.Namespace) -> tuple[dict[int, str], dict[str, str], dict[str, str],
                                                     dict[str, float]]:
    """Claim 4's parts of the --ablation runs and the paper's numbers, from the config (PaperPlan)."""
    from g2a.config import dataset_spec, default_datasets, load_config
    from g2a.workflow import PaperPlan

    config = load_config(args.config)
    name = args.dataset or (default_datasets(config) or list(config["datasets"]))[0]
    plan = PaperPlan(dataset_spec(config, name), Path("results"), config)
    given = {run.name for run in _runs(args.ablation)}
    sampling, without, against = plan.claim_ablations()
    sampling = {k: run for k, run in sampling.items() if run in given}
    without = {part: run for part, run in without.items() if run in given and against.get(run, run) in given}
    against = {run: base for run, base in against.items() if run in without.values()}
    return (sampling if len(sampling) > 1 else {}), without, against, plan.claim_numbers()


def _qualitative(args: argparse.Namespace, provenance: dict[str, str]) -> int:
    from g2a.config import dataset_spec, default_threads, load_config
    from g2a.device import resolve_device, set_threads
    from g2a.figures import qualitative_figure

    config = load_config(args.config)
    spec = dataset_spec(config, args.dataset)
    set_threads(args.threads if args.threads is not None else default_threads()["eval"])
    device = resolve_device(args.device or config.get("device", "auto"))
    models = {name: Path(p) for name, p in _pairs(args.model, "--model")}
    stores = [(label, Path(p)) for label, p in _pairs(args.store, "--store")]
    qualitative_figure(models, stores, spec.palette, spec.ignore_index, Path(args.plot), args.frames, device,
                       provenance, spec.classes)
    columns = ", ".join(["image", "ground truth", *models])
    print(f"wrote {args.plot}: {len(stores)} store(s) x {args.frames} frame(s), columns: {columns}")
    return 0


def _index(args: argparse.Namespace) -> int:
    """One Markdown page: each section's table inline, each figure as an image beside the page."""
    from g2a.io import atomic_path

    out = Path(args.markdown)
    parts = ["# The paper's tables and figures", ""]
    for title, file in _pairs(args.section, "--section"):
        path = Path(file)
        if not path.is_file():
            raise G2AError(f"section {title!r}: {path} not found", fix="build it first (snakemake makes it)")
        link = Path(os.path.relpath(path.resolve(), out.resolve().parent)).as_posix()  # from the page's folder
        body = f"![{title}]({link})" if path.suffix == ".png" else path.read_text().rstrip()
        parts += [f"## {title}", "", body, ""]
    with atomic_path(out) as tmp:
        tmp.write_text("\n".join(parts))
    print(f"wrote {out}")
    return 0


_TABLES = {"main": _main, "generalisation": _generalisation, "ablations": _ablations,
           "adaptability": _adaptability, "progression": _progression, "per-class": _per_class, "claims": _claims}
