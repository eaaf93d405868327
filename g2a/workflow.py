"""The progressive chain as files: which stage reads and writes which path (used by the Snakefile).

Paths, under `results/<dataset>/`:
  frames/<list>.h5                    frame store of one CSV list (g2a prepare)
  <chain>/N<i>.pt, N<i>.curve.csv     checkpoint of stage i and its training curve (g2a train)
  <chain>/shards/X<k>_by_N<j>.h5      pseudo-labels of height k made by N_j (g2a pseudolabel)
  eval_N<i>.csv                       evaluation of the main chain's N_i (g2a eval); other chains:
  <chain>/eval_N<i>.csv
  [seeds/<s>/]baselines/[upto<i>/]<method>.pt, eval_<method>.csv   the baselines (of a seed, up to h_i)
  paper/                              the paper's tables and figures (g2a.paper)
Stage i trains on Ψ_i = ground truth of height 1 ∪ X_k by N_k (k = 2..i-1, refreshed after stage k)
∪ X_i by N_{i-1} (nearest-neighbour pseudo-labels), plus the unlabelled frames U_i for MixView.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from g2a.data.layouts import csv_path, missing_list_error, read_frame_list
from g2a.data.spec import DatasetSpec, FrameList, HeightSpec
from g2a.errors import ConfigError, DataError

MAIN_CHAIN = "ours"
# the paper target's index: (section title, file under results/<ds>/paper/), tables as Markdown, figures as PNG
PAPER_SECTIONS = (
    ("The paper's claims, measured", "claims.md"),
    ("Main table (paper Tables 3/4)", "main_table.md"),
    ("mIoU against flight height", "miou_vs_height.png"),
    ("Generalisation to the test sequence (Table 5)", "generalisation.md"),
    ("Adaptability to the maximum height (Fig. 8)", "adaptability.md"),
    ("Adaptability plot", "adaptability.png"),
    ("Progression of N_i (Fig. 9)", "progression.md"),
    ("Progression plot", "progression.png"),
    ("Ablations (Fig. 10)", "ablations.md"),
    ("Ablations plot", "ablations.png"),
    ("Per-class IoU (Tables 8/9)", "per_class.md"),
    ("Predictions (Fig. 6/7)", "qualitative.png"),
)
# beyond the paper, where every height's training frames carry true labels (not AIRs-Street)
PSEUDOLABEL_QUALITY_SECTION = ("Pseudo-label quality of the chain (beyond the paper)", "pseudolabel_quality.md")
BASELINES = ("ground_only", "pseudo_labeling", "classmix", "oracle")
SEEDS = "seeds"
VARIANT_SECTIONS = ("ablations", "variants")  # config sections of chains beside the method


def split_seed(name: str) -> tuple[str, int | None]:
    """'variants/x/seeds/2' -> ('variants/x', 2); 'seeds/1' -> ('ours', 1); 'ours' -> ('ours', None)."""
    parts = name.split("/")
    if len(parts) >= 2 and parts[-2] == SEEDS:
        if not parts[-1].isdigit():
            raise ConfigError(f"chain {name!r}: the seed must be a whole number", fix="e.g. seeds/1")
        return "/".join(parts[:-2]) or MAIN_CHAIN, int(parts[-1])
    return name, None


@dataclass(frozen=True)
class Chain:
    """One progressive chain over the heights of a data set: the method, one of its variants, or a seed.

    `name` is "ours" (the method), "ablations/<v>" (config `ablations:`, the paper's Fig. 10),
    "variants/<v>" (config `variants:`, improvements beyond the paper), or any of these with
    "/seeds/<s>" appended ("seeds/<s>" alone: the method) to repeat it with train seed s. A variant may
    sample every `interval`-th height (the paper's Table 7), drop the nearest-neighbour pseudo-labels
    (Ψ_i = heights 1..i-1 only), or override train settings of the stages i >= 2 and pseudo-label options.
    N_1 (Ground-only) is shared by every chain of one seed.
    """

    spec: DatasetSpec
    results: Path
    name: str = MAIN_CHAIN
    interval: int = 1
    nearest_neighbour: bool = True
    train: tuple[tuple[str, Any], ...] = ()  # overrides of the stages i >= 2
    pseudolabel: tuple[tuple[str, Any], ...] = ()  # overrides of `pseudolabel:`
    seed: int | None = None  # None: the config's train.seed

    @classmethod
    def from_config(cls, spec: DatasetSpec, results: Path, config: dict[str, Any], name: str = MAIN_CHAIN) -> Chain:
        """The chain called `name` (see the class docstring)."""
        base, seed = split_seed(name)
        if base == MAIN_CHAIN:
            return cls(spec, results, name, seed=seed)
        section, _, variant = base.partition("/")
        if section not in VARIANT_SECTIONS:
            raise ConfigError(f"unknown chain {name!r}",
                              fix="use ours, seeds/<s>, ablations/<name> or variants/<name> (+ /seeds/<s>)")
        entries = config.get(section) or {}
        if variant not in entries:
            raise ConfigError(f"no {section[:-1]} {variant!r} in the config (known: {', '.join(sorted(entries))})",
                              fix=f"add it under `{section}:` or pick a known one")
        entry = entries[variant]
        interval = int(entry.get("interval", 1))
        if not 1 <= interval < len(spec.heights):
            raise ConfigError(
                f"invalid config key {section}.{variant}.interval: {interval} leaves data set {spec.name!r} "
                f"({len(spec.heights)} heights) no chain from the ground view to a flight height",
                fix=f"use an interval from 1 to {len(spec.heights) - 1} (h_1 and every interval-th height after it)",
            )
        return cls(spec, results, name, interval, bool(entry.get("nearest_neighbour", True)),
                   tuple(sorted(entry.get("train", {}).items())), tuple(sorted(entry.get("pseudolabel", {}).items())),
                   seed)

    @property
    def heights(self) -> tuple[HeightSpec, ...]:
        """The heights this chain trains on: h_1 and every `interval`-th height after it."""
        return self.spec.heights[:: self.interval]

    @property
    def length(self) -> int:
        return len(self.heights)

    def height(self, i: int) -> HeightSpec:
        """h_i (1-based, as in the paper)."""
        if not 1 <= i <= self.length:
            raise ConfigError(
                f"data set {self.spec.name!r} has {self.length} heights in chain {self.name!r}, "
                f"so there is no stage N{i}",
                fix=f"ask for eval_N1.csv … eval_N{self.length}.csv",
            )
        return self.heights[i - 1]

    def settings(self, config: dict[str, Any], i: int) -> dict[str, Any]:
        """Effective train settings of stage i of this chain."""
        settings = stage_settings_dict(config, i)
        if i >= 2:
            settings.update(dict(self.train))
        if self.seed is not None:
            settings["seed"] = self.seed
        return settings

    def pseudolabel_options(self, config: dict[str, Any]) -> dict[str, Any]:
        """`pseudolabel:` of the config with this chain's overrides."""
        return {**config.get("pseudolabel", {}), **dict(self.pseudolabel)}

    # --- paths ---
    @property
    def root(self) -> Path:
        return self.results / self.spec.name

    def frames(self, list_name: str) -> Path:
        return self.root / "frames" / f"{list_name}.h5"

    def train_frames(self, i: int) -> Path:
        return self.frames(self.height(i).train.name)

    @property
    def replica(self) -> Path:
        """Folder of this chain's seed below results/<dataset>/: the root itself, or seeds/<s>."""
        return self.root if self.seed is None else self.root / SEEDS / str(self.seed)

    def checkpoint(self, i: int) -> Path:
        if i == 1:  # Ground-only N_1 is the same model in every chain of a seed
            return self.root / MAIN_CHAIN / "N1.pt" if self.seed is None else self.replica / "N1.pt"
        return self.root / self.name / f"N{i}.pt"

    def curve(self, i: int) -> Path:
        return self.root / self.name / f"N{i}.curve.csv"

    def state(self, i: int) -> Path:
        return self.root / ".state" / self.name / f"N{i}.state"

    def shard(self, k: int, j: int) -> Path:
        return self.root / self.name / "shards" / f"X{k}_by_N{j}.h5"

    def eval_csv(self, i: int) -> Path:
        if self.name == MAIN_CHAIN:
            return self.root / f"eval_N{i}.csv"
        return self.root / self.name / f"eval_N{i}.csv"

    @staticmethod
    def name_of_eval_dir(eval_dir: str) -> str:
        """Chain name of an eval CSV's folder below results/<ds>/: '' -> ours, 'ablations/x/' -> ablations/x,
        'seeds/1/' -> seeds/1."""
        return eval_dir.rstrip("/") or MAIN_CHAIN

    # --- what each stage reads ---
    def psi(self, i: int) -> list[tuple[Path, Path | None]]:
        """Ψ_i as (frame store, label shard or None for ground truth)."""
        self.height(i)
        sources: list[tuple[Path, Path | None]] = [(self.train_frames(1), None)]
        sources += [(self.train_frames(k), self.shard(k, k)) for k in range(2, i)]
        if i >= 2 and self.nearest_neighbour:
            sources.append((self.train_frames(i), self.shard(i, i - 1)))
        return sources

    def unlabelled(self, i: int) -> list[Path]:
        """U_i, the frames of height i that stage i's MixView labels with N_i (none for Ground-only N_1)."""
        return [self.train_frames(i)] if i >= 2 else []

    def stores_read(self, i: int) -> list[Path]:
        """Every frame store `train_i` reads: Ψ_i's and U_i (not in Ψ_i without nearest-neighbour labels)."""
        return sorted({store for store, _ in self.psi(i)} | set(self.unlabelled(i)))

    def producers(self, i: int) -> list[tuple[Path, Path]]:
        """(label shard, the checkpoint that must have made it) for each shard of Ψ_i: X_k by N_j is N_j's."""
        made_by = [(self.shard(k, k), self.checkpoint(k)) for k in range(2, i)]
        if i >= 2 and self.nearest_neighbour:
            made_by.append((self.shard(i, i - 1), self.checkpoint(i - 1)))
        return made_by

    def pseudolabel_outputs(self, i: int) -> dict[str, Path]:
        """What `pseudolabel_i` writes with N_{i-1}: X_i (nearest neighbour) and the refreshed X_{i-1}."""
        outputs = {"nearest": self.shard(i, i - 1)}
        if i - 1 >= 2:
            outputs["refresh"] = self.shard(i - 1, i - 1)
        return outputs

    def shards(self) -> list[Path]:
        """Every label shard the chain makes: X_i by N_{i-1} (i = 2..n) and N_i's re-label X_i by N_i (i < n)."""
        return [shard for i in range(2, self.length + 1) for shard in self.pseudolabel_outputs(i).values()]

    def shard_stores(self) -> list[Path]:
        """The frame stores `shards()` label (the training frames of heights 2..n), which a shard names inside."""
        return [self.train_frames(i) for i in range(2, self.length + 1)]

    def eval_targets(self) -> list[tuple[str, float, Path]]:
        """Every evaluation height of the data set and the test sequence, as (sequence, height, frame store)."""
        targets = [(h.sequence, h.height, self.frames(h.eval.name)) for h in self.spec.heights if h.eval is not None]
        if self.spec.test is not None:
            targets.append((self.spec.test.name, float("nan"), self.frames(self.spec.test.name)))
        return targets


def dropped_parts(ablation: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Each part of the method that an `ablations:` entry drops, with the rest of what the entry changes."""
    parts = []
    if ablation.get("nearest_neighbour") is False:
        parts.append(("nearest-neighbour pseudo-labelling",
                      {key: value for key, value in ablation.items() if key != "nearest_neighbour"}))
    train = dict(ablation.get("train") or {})
    if train.get("unlabelled_loss") == "none":
        del train["unlabelled_loss"]
        rest = {key: value for key, value in ablation.items() if key != "train"}
        parts.append(("MixView", rest | ({"train": train} if train else {})))
    return parts


def freeze_config(config: dict[str, Any], path: Path) -> tuple[Path, Path]:
    """Write the effective config (files plus command-line overrides) for the jobs, if it changed, and its
    snapshot beside it, named by its hash and never rewritten: (effective file, snapshot).

    The effective file's path is what the rules' params name (so that a config change alone reruns nothing);
    its contents follow the latest invocation in the folder, a dry run included. A job reads the snapshot its
    own run was planned with instead (g2a.config.load_config, through the environment the Snakefile sets).
    """
    import yaml

    from g2a.io import atomic_path

    plain = json.loads(json.dumps(config, default=str))  # Snakemake hands in dict subclasses
    text = yaml.safe_dump(plain, sort_keys=True)
    snapshot = path.with_name(f"{hashlib.sha256(text.encode()).hexdigest()[:16]}.yaml")
    for target in (snapshot, path):
        if not target.is_file() or target.read_text() != text:
            with atomic_path(target) as tmp:
                tmp.write_text(text)
    return path, snapshot


def prepare_params(spec: DatasetSpec, list_name: str) -> dict[str, Any]:
    """What the frame store of one frame list is made from, as the `prepare` job's param: a palette colour,
    `synth.workers` or another height's list reruns no `prepare` job (the synthetic data's own options rerun
    `synth`, whose manifest is `prepare`'s input). For data of your own, the files the list names stand in for
    the root (`listed_files_stamp`): an image or label edited in place re-prepares its store."""
    lists = {frame_list.name: frame_list for frame_list in spec.frame_lists()}
    if list_name not in lists:
        raise ConfigError(f"data set {spec.name!r} has no frame list {list_name!r}",
                          fix=f"use one of {', '.join(lists)}")
    made_from = {"root": str(spec.root)} if "synth" in spec.extra else {
        "files": listed_files_stamp(spec, lists[list_name])}
    return {"layout": spec.layout, **made_from, "classes": list(spec.classes), "ignore_index": spec.ignore_index,
            "resolution": list(spec.resolution), "list": dataclasses.asdict(lists[list_name])}


def raw_data_stamps(spec: DatasetSpec) -> dict[str, str]:
    """`listed_files_stamp` of every frame list of a data set of your own (the `inspect` job's param: its
    montage and class shares read every list's files); none for generated data, which reruns with `synth`."""
    if "synth" in spec.extra:
        return {}
    return {frame_list.name: listed_files_stamp(spec, frame_list) for frame_list in spec.frame_lists()}


def listed_files_stamp(spec: DatasetSpec, frame_list: FrameList) -> str:
    """A hash of (path under the root, size, modification time) of a list's CSV and of every image and label it
    names, as `g2a prepare` resolves them: any of them edited, replaced or another file found instead changes
    it. A bad row or a missing file is its DataError, raised while the workflow is planned (nothing is rerun,
    so no finished store is deleted)."""
    files = [csv_path(spec, frame_list)]
    files += [path for ref in read_frame_list(spec, frame_list) for path in (ref.image, ref.label) if path]
    digest = hashlib.sha256()
    for path in files:
        status = path.stat()
        shown = path.relative_to(spec.root) if path.is_relative_to(spec.root) else path
        digest.update(f"{shown}\0{status.st_size}\0{status.st_mtime_ns}\n".encode())
    return digest.hexdigest()[:16]


def frame_list_csvs(spec: DatasetSpec, list_name: str | None = None) -> list[Path]:
    """The CSV files of a data set's frame lists (or of one): a `prepare` job's inputs, so an edited list of
    your own data re-prepares its store. A missing one is a DataError naming it, raised while the workflow is
    planned: as an input left out it would make snakemake rerun `prepare`, deleting the store made from it."""
    lists = [fl for fl in spec.frame_lists() if list_name is None or fl.name == list_name]
    missing = [fl for fl in lists if not csv_path(spec, fl).is_file()]
    if missing:
        error = missing_list_error(spec, missing[0])
        raise DataError(error.message + (f" (and {len(missing) - 1} more of its lists)" if len(missing) > 1 else ""),
                        path=error.path, fix=error.fix + "; the frame stores already made from it are kept")
    return [csv_path(spec, fl) for fl in lists]


def synth_params(spec: DatasetSpec) -> dict[str, Any]:
    """What decides the synthetic data, as the `synth` job's param: its `synth:` options (not `workers`: any
    count writes the same bytes) and every sequence it renders: each height's value, folder and the lists that
    name its frames, and the test list (whose random heights span the flight heights). A height added, moved
    or renamed regenerates the data, rather than leaving frames of the old heights under the new ones."""
    options = {key: value for key, value in (spec.extra.get("synth") or {}).items() if key != "workers"}
    sequences = [[h.height, h.sequence, *([fl.csv, fl.base] for fl in (h.train, h.eval) if fl is not None)]
                 for h in spec.heights]
    test = None if spec.test is None else [spec.test.csv, spec.test.base]
    return {"options": options, "sequences": sequences, "test": test}


def training_params(settings: dict[str, Any], model: dict[str, Any] | None) -> dict[str, Any]:
    """A training job's hyperparameters as one param (Snakemake compares it as a whole, so swapped values are
    noticed): the settings that decide what it computes (`StageSettings.decisive_dict`) and the model, with
    its defaults filled in (`decoder_channels: 256` written out, or `weights_file: null` left out, retrains
    nothing)."""
    from g2a.train.settings import model_settings, stage_settings

    return {"train": stage_settings(settings).decisive_dict(), "model": dataclasses.asdict(model_settings(model))}


def stage_settings_dict(config: dict[str, Any], i: int) -> dict[str, Any]:
    """The effective train settings of stage i: `train:` with `stages.<i>` on top; N_1 trains supervised."""
    settings = {**config.get("train", {}), **config.get("stages", {}).get(str(i), {})}
    if i == 1:
        settings["unlabelled_loss"] = "none"  # Ground-only: height 1's labels alone, no MixView
        settings["init"] = "scratch"
    return settings


@dataclass(frozen=True)
class Baselines:
    """The comparison models of one data set and seed, trained with the same trainer (paper Sec. V, plus an
    Oracle). `stages` < the chain's length trains them on heights 1..stages only (the paper's Fig. 8)."""

    chain: Chain
    stages: int | None = None  # None: every height of the chain

    @property
    def length(self) -> int:
        return self.chain.length if self.stages is None else self.stages

    @property
    def root(self) -> Path:
        root = self.chain.replica / "baselines"
        return root if self.length == self.chain.length else root / f"upto{self.length}"

    def checkpoint(self, method: str) -> Path:
        if method == "ground_only":  # Ground-only is the chain's N_1
            return self.chain.checkpoint(1)
        return self.root / f"{method}.pt"

    def curve(self, method: str) -> Path:
        return self.root / f"{method}.curve.csv"

    def state(self, method: str) -> Path:
        return self.chain.root / ".state" / self.root.relative_to(self.chain.root) / f"{method}.state"

    def shard(self, k: int) -> Path:
        """Pseudo-labels of height k made by N_1 (the Pseudo-Labeling baseline labels every height at once)."""
        return self.chain.replica / "baselines" / "shards" / f"X{k}_by_N1.h5"

    def eval_csv(self, method: str) -> Path:
        if self.length == self.chain.length:
            return self.chain.replica / f"eval_{method}.csv"
        return self.root / f"eval_{method}.csv"

    @staticmethod
    def of_dirs(spec: DatasetSpec, results: Path, config: dict[str, Any], replica: str, upto: str) -> Baselines:
        """The Baselines of a seed folder ('' or 'seeds/<s>/') and a height folder ('' or 'upto<i>/')."""
        chain = Chain.from_config(spec, results, config, replica.rstrip("/") or MAIN_CHAIN)
        stages = int(upto.strip("/").removeprefix("upto")) if upto else None
        if stages is not None and not 2 <= stages < chain.length:  # all heights: the folder without upto<i>/
            raise ConfigError(f"baselines up to stage {stages}: data set {spec.name!r} has {chain.length} heights",
                              fix=f"use upto2 … upto{chain.length - 1}, or baselines/ itself for all "
                                  f"{chain.length}")
        return Baselines(chain, stages)

    def producers(self, method: str) -> list[tuple[Path, Path]]:
        """(label shard, the checkpoint that must have made it) of a baseline: N_1 made every shard."""
        return [(shard, self.chain.checkpoint(1)) for _, shard in self.sources(method)[0] if shard]

    def sources(self, method: str) -> tuple[list[tuple[Path, Path | None]], list[Path]]:
        """(labelled sources, unlabelled stores) of a trained baseline."""
        chain = self.chain
        ground = [(chain.train_frames(1), None)]
        flight = range(2, self.length + 1)
        if method == "pseudo_labeling":  # Lee 2013: N_1's labels of every flight height
            return ground + [(chain.train_frames(k), self.shard(k)) for k in flight], []
        if method == "classmix":  # Olsson et al.: mixing between unlabelled images, EMA teacher
            return ground, [chain.train_frames(k) for k in flight]
        if method == "oracle":  # true labels of every height: the upper bound
            unlabelled = [h for h in chain.heights[1 : self.length] if not h.train.labelled]
            if unlabelled:
                raise ConfigError(
                    f"data set {chain.spec.name!r} has no labels for the training frames of "
                    f"{', '.join(h.sequence for h in unlabelled)}, so there is no Oracle",
                    fix="the Oracle needs a fully labelled data set such as AirSim-Drone or the synthetic one",
                )
            return ground + [(chain.train_frames(k), None) for k in flight], []
        raise ConfigError(f"unknown baseline {method!r}", fix=f"use one of {', '.join(BASELINES)}")


def train_launcher(settings: dict[str, Any]) -> str:
    """The command a training job starts: `g2a`, or torchrun with `train.processes` processes (one per GPU).

    `--standalone` rendezvous on a free local port, so several multi-GPU jobs can share a node.
    """
    processes = int(settings.get("processes", 1))
    if processes == 1:
        return "g2a"
    return f"torchrun --standalone --nproc_per_node={processes} -m g2a.cli"


STAGE_RULES = ("pseudolabel", "train", "eval")  # rules made once per stage: <family>_<i>


def stage_rule_names(family: str, stages: int) -> list[str]:
    """The rules of one family for a chain of `stages` heights: train_1 … train_n (pseudo-labelling from 2)."""
    first = 2 if family == "pseudolabel" else 1
    return [f"{family}_{i}" for i in range(first, stages + 1)]


def stage_numbers_without_rules(stages: int) -> str:
    """A regex of the stage numbers no stage rule has for `stages` heights: 0, a leading zero, or above `stages`
    (a catch-all rule turns a target such as eval_N11.csv into an error naming the stages there are)."""
    digits = str(stages)
    above = ["[1-9]" + "[0-9]" * len(digits) + "[0-9]*"]  # more digits (no {n,}: Snakemake's patterns lack it)
    for k, digit in enumerate(digits):  # as many digits: the same up to k, then a larger digit
        if digit != "9":
            above.append(f"{digits[:k]}[{int(digit) + 1}-9]" + "[0-9]" * (len(digits) - k - 1))
    return "|".join(["0[0-9]*", *above])


def expand_stage_patterns(overrides: Mapping[str, Any], stages: int, what: str, by_key: bool = False) -> dict[str, Any]:
    """Per-rule overrides (a profile's set-threads or set-resources) with each `<family>_*` entry given to
    every stage's rule of that family; other names are kept as they are.

    A rule's own entry wins over its pattern's: whole (threads), or with `by_key` key by key, in the type of
    the rule's own entry (resources, as Snakemake lays one rule's override over its own resources). A profile
    cannot know how many heights a config has, and its per-rule entries name rules exactly.
    """
    expanded = dict(overrides)
    for key, value in overrides.items():
        if "*" not in key:
            continue
        family = key.removesuffix("_*")
        if family not in STAGE_RULES:
            patterns = ", ".join(f"{f}_*" for f in STAGE_RULES)
            raise ConfigError(
                f"{what}: {key!r} names no rules: a pattern stands only for every stage's rule of one kind",
                fix=f"use {patterns}, or name the rule itself (for example train_baseline)",
            )
        for rule in stage_rule_names(family, stages):
            if rule not in overrides:
                expanded[rule] = value
            elif by_key:
                own = overrides[rule]
                expanded[rule] = type(own)({**value, **own})
    return expanded


def pseudolabel_args(options: dict[str, Any]) -> str:
    """A chain's `pseudolabel:` options (confidence threshold, labelling views) as `g2a pseudolabel` options.

    Every one is explicit, so that a chain's override wins over the config file the command also reads.
    """
    confidence = options.get("confidence")
    scales = " ".join(str(float(scale)) for scale in options.get("scales", [1.0]))
    hflip = "--hflip" if options.get("hflip") else "--no-hflip"
    return f"--confidence {'none' if confidence is None else confidence} --scales {scales} {hflip}"


def baseline_settings_dict(config: dict[str, Any], method: str, seed: int | None = None) -> dict[str, Any]:
    """`train:` with `baselines.train` and `baselines.<method>` on top; the method fixes the unlabelled loss."""
    baselines = config.get("baselines", {})
    settings = {**config.get("train", {}), "init": "scratch", **baselines.get("train", {}),
                **baselines.get(method, {})}
    settings["unlabelled_loss"] = "classmix" if method == "classmix" else "none"
    if seed is not None:
        settings["seed"] = seed
    return settings


@dataclass(frozen=True)
class PaperPlan:
    """Which eval CSVs, checkpoints and frame stores each of the paper's tables reads (config `paper:`).

    Seeds: the main table's methods run once per seed in `paper.seeds`; the config's train.seed is the main
    chain (results/<ds>/), any other seed s lives in results/<ds>/seeds/<s>/. The ablations run once per seed
    in `paper.ablation_seeds` (default: train.seed alone); adaptability and progression use the main seed only.
    """

    spec: DatasetSpec
    results: Path
    config: dict[str, Any]

    @property
    def options(self) -> dict[str, Any]:
        return self.config.get("paper") or {}

    @property
    def root(self) -> Path:
        return self.results / self.spec.name

    @property
    def out(self) -> Path:
        return self.root / "paper"

    @property
    def main_seed(self) -> int:
        return int(self.config.get("train", {}).get("seed", 0))

    @property
    def seeds(self) -> list[int]:
        return [int(s) for s in self.options.get("seeds", [self.main_seed])]

    @property
    def ablation_seeds(self) -> list[int]:
        return [int(s) for s in self.options.get("ablation_seeds", [self.main_seed])]

    def replica(self, seed: int) -> str:
        """'' for the main seed, 'seeds/<s>/' for another."""
        return "" if seed == self.main_seed else f"{SEEDS}/{seed}/"

    def chain(self, name: str = MAIN_CHAIN) -> Chain:
        return Chain.from_config(self.spec, self.results, self.config, name)

    def seed_chain(self, name: str, seed: int) -> Chain:
        """The chain `name` ("ours", "ablations/<v>", "variants/<v>") trained with train seed `seed`."""
        if seed == self.main_seed:
            return self.chain(name)
        return self.chain(f"{SEEDS}/{seed}" if name == MAIN_CHAIN else f"{name}/{SEEDS}/{seed}")

    def _names(self, section: str) -> list[str]:
        known = list(self.config.get(section) or {})
        chosen = self.options.get(section, known)
        unknown = sorted(set(chosen) - set(known))
        if unknown:
            raise ConfigError(f"paper.{section} names {', '.join(unknown)}, which `{section}:` does not define",
                              fix=f"add them under `{section}:` or remove them from paper.{section}")
        return list(chosen)

    def _per_seed(self, relative: str) -> list[Path]:
        return [self.root / f"{self.replica(seed)}{relative}" for seed in self.seeds]

    def main_runs(self) -> list[tuple[str, list[Path]]]:
        """Rows of the main table: (method, its final model's eval CSV per seed)."""
        n = self.chain().length
        runs = [("Ground-only", self._per_seed("eval_N1.csv")),
                ("Pseudo-Labeling", self._per_seed("eval_pseudo_labeling.csv")),
                ("ClassMix", self._per_seed("eval_classmix.csv")),
                ("Ours", self._per_seed(f"eval_N{n}.csv"))]
        for variant in self._names("variants"):
            runs.append((f"Ours + {variant}", self._final_evals(f"variants/{variant}", self.seeds)))
        if self.has_oracle:
            runs.append(("Oracle", self._per_seed("eval_oracle.csv")))
        return runs

    @property
    def has_oracle(self) -> bool:
        """Whether every height's training frames are labelled (AIRs-Street's are not: no Oracle there)."""
        return all(h.train.labelled for h in self.chain().heights[1:])

    def _final_evals(self, name: str, seeds: list[int]) -> list[Path]:
        """The eval CSV of the chain `name`'s final model, one per seed."""
        return [chain.eval_csv(chain.length) for chain in (self.seed_chain(name, seed) for seed in seeds)]

    def ablation_runs(self) -> list[tuple[str, list[Path]]]:
        """Rows of the ablation table: Ground-only, the method (interval 1 m) and each ablation's final model, one
        eval CSV per seed of `paper.ablation_seeds` (claim 4 compares each ablation with Ours on the same seeds)."""
        seeds = self.ablation_seeds
        runs = [("Ground-only", [self.seed_chain(MAIN_CHAIN, seed).eval_csv(1) for seed in seeds]),
                ("Ours", self._final_evals(MAIN_CHAIN, seeds))]
        runs += [(name, self._final_evals(f"ablations/{name}", seeds)) for name in self._names("ablations")]
        return runs

    def claim_ablations(self) -> tuple[dict[int, str], dict[str, str], dict[str, str]]:
        """For claim 4: the ablation run of each sampling interval, of each part of the method dropped, and the
        run each of those is compared with where it is not Ours.

        Found by what an ablation changes, not by its name: `{interval: k}` alone samples every k-th height,
        `{train: {unlabelled_loss: none}}` alone drops MixView, `{nearest_neighbour: false}` alone drops the
        nearest-neighbour pseudo-labels. An ablation that drops a part on top of another ablation's changes
        (`{nearest_neighbour: false, train: {init: scratch}}` beside `scratch: {train: {init: scratch}}`) is
        that part's claim against that ablation, keyed "<part> (against <other>)".
        """
        entries = {name: self.config["ablations"][name] or {} for name in self._names("ablations")}
        sampling: dict[int, str] = {1: "Ours"}
        without: dict[str, str] = {}
        against: dict[str, str] = {}
        for name, entry in entries.items():
            if set(entry) == {"interval"}:
                sampling.setdefault(int(entry["interval"]), name)
            for part, rest in dropped_parts(entry):
                if not rest:
                    without.setdefault(part, name)
                    continue
                base = next((other for other, changes in entries.items() if changes == rest), None)
                if base is not None and f"{part} (against {base})" not in without:
                    without[f"{part} (against {base})"] = name
                    against[name] = base
        return (sampling if len(sampling) > 1 else {}), without, against

    def claim_numbers(self) -> dict[str, float]:
        """The paper's numbers that the claims compare against: the data set's `claims:` over `paper.claims`
        (g2a.claims has AirSim-Drone's for what neither sets)."""
        numbers = {**(self.options.get("claims") or {}), **(self.spec.extra.get("claims") or {})}
        return {key: float(value) for key, value in numbers.items()}

    def adaptability_stages(self) -> list[int]:
        """The maximum stages of Fig. 8 (`paper.adaptability_stages`), those past this data set's last stage
        left out (one config serves AirSim-Drone's 10 stages and AIRs-Street's 9)."""
        n = self.chain().length
        stages = [int(i) for i in self.options.get("adaptability_stages", range(2, n + 1))]
        if any(i < 2 for i in stages):
            raise ConfigError(f"paper.adaptability_stages has {[i for i in stages if i < 2]}: a maximum stage is "
                              "at least 2", fix=f"use stages 2..{n} for data set {self.spec.name!r}")
        kept = [i for i in stages if i <= n]
        if not kept:
            raise ConfigError(f"paper.adaptability_stages {stages}: data set {self.spec.name!r} has stages 2..{n}",
                              fix=f"add stages within 2..{n}")
        return kept

    def adaptability_curves(self) -> list[tuple[str, float, Path]]:
        """(method, maximum height h_i, eval CSV of that method trained up to h_i)."""
        chain = self.chain()
        curves = []
        for i in self.adaptability_stages():
            top = chain.height(i).height
            baselines = Baselines(chain, None if i == chain.length else i)
            curves += [("Ground-only", top, chain.eval_csv(1)),
                       ("Pseudo-Labeling", top, baselines.eval_csv("pseudo_labeling")),
                       ("ClassMix", top, baselines.eval_csv("classmix")),
                       ("Ours", top, chain.eval_csv(i))]
        return curves

    def progression(self) -> dict[int, Path]:
        chain = self.chain()
        return {i: chain.eval_csv(i) for i in range(1, chain.length + 1)}

    def per_class(self) -> dict[str, Path]:
        return {"Ground-only": self.root / "eval_N1.csv", "Ours": self.root / f"eval_N{self.chain().length}.csv"}

    def shares(self) -> Path:
        return self.root / "inspect" / "summary.json"

    def qualitative_models(self) -> dict[str, Path]:
        chain = self.chain()
        baselines = Baselines(chain)
        return {"Ground-only": chain.checkpoint(1), "Pseudo-Labeling": baselines.checkpoint("pseudo_labeling"),
                "ClassMix": baselines.checkpoint("classmix"), "Ours": chain.checkpoint(chain.length)}

    def qualitative_stores(self) -> list[tuple[str, Path]]:
        """(label, evaluation frame store) of the heights shown (default: the lowest, middle and top)."""
        chain = self.chain()
        evaluated = [h for h in self.spec.heights if h.eval is not None and h.height > self.spec.heights[0].height]
        if not evaluated:
            raise ConfigError(f"data set {self.spec.name!r} has no evaluation frames of a flight height",
                              fix="give a height above the ground view an eval: list (labelled frames)")
        wanted = (self.options.get("qualitative") or {}).get("heights")
        if wanted is None:
            picks = sorted({0, len(evaluated) // 2, len(evaluated) - 1})
            shown = [evaluated[k] for k in picks]
        else:
            by_height = {h.height: h for h in evaluated}
            missing = [w for w in wanted if float(w) not in by_height]
            if missing:
                raise ConfigError(f"paper.qualitative.heights has {missing}, which are not evaluation heights "
                                  f"of {self.spec.name!r} ({', '.join(f'{h:g}' for h in sorted(by_height))})",
                                  fix="name heights from that list, or leave out paper.qualitative.heights")
            shown = [by_height[float(w)] for w in wanted]
        return [(f"{h.height:g} m", chain.frames(h.eval.name)) for h in shown]

    def qualitative_frames(self) -> int:
        return int((self.options.get("qualitative") or {}).get("frames", 1))

    @property
    def has_test(self) -> bool:
        """Whether the data set has a test sequence for Table 5 (AIRs-Street has none)."""
        return self.spec.test is not None

    def outputs(self) -> list[Path]:
        """Every file of the paper target."""
        names = ["main_table.csv", "main_table.md", "miou_vs_height.png", "adaptability.csv", "adaptability.md",
                 "adaptability.png", "progression.csv", "progression.md", "progression.png", "ablations.csv",
                 "ablations.md", "ablations.png", "per_class.csv", "per_class.md", "qualitative.png", "claims.csv",
                 "claims.md"]
        if self.has_test:
            names += ["generalisation.csv", "generalisation.md"]
        if self.has_oracle:
            names += ["pseudolabel_quality.csv", "pseudolabel_quality.md"]
        return [self.out / name for name in names]

    def sections(self) -> list[tuple[str, Path]]:
        """(title, file) of each section of the paper target's index, in order."""
        sections = [*PAPER_SECTIONS, PSEUDOLABEL_QUALITY_SECTION] if self.has_oracle else list(PAPER_SECTIONS)
        return [(title, self.out / name) for title, name in sections
                if self.has_test or name != "generalisation.md"]
