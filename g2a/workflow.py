"""The progressive chain as files: which stage reads and writes which path (used by the Snakefile).

Paths, under `results/<dataset>/`:
  frames/<list>.h5                    frame store of one CSV list (g2a prepare)
  <chain>/N<i>.pt, N<i>.curve.csv     checkpoint of stage i and its training curve (g2a train)
  <chain>/shards/X<k>_by_N<j>.h5      pseudo-labels of height k made by N_j (g2a pseudolabel)
  eval_N<i>.csv                       evaluation of the main chain's N_i (g2a eval); other chains:
  <chain>/eval_N<i>.csv
Stage i trains on Ψ_i = ground truth of height 1 ∪ X_k by N_k (k = 2..i-1, refreshed after stage k)
∪ X_i by N_{i-1} (nearest-neighbour pseudo-labels), plus the unlabelled frames U_i for MixView.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from g2a.data.spec import DatasetSpec, HeightSpec
from g2a.errors import ConfigError

MAIN_CHAIN = "ours"
BASELINES = ("ground_only", "pseudo_labeling", "classmix", "oracle")
PACKAGE_DIR = Path(__file__).resolve().parent

# sources whose change reruns a rule kind (README, "What triggers a rerun")
RULE_SOURCES = {
    "synth": ["synth", "io.py"],
    "prepare": ["data", "io.py"],
    "pseudolabel": ["pseudolabel.py", "inference.py", "models", "augment.py", "data/shard.py"],
    "train": ["train", "models", "mixview.py", "losses.py", "augment.py", "data/shard.py"],
    "eval": ["evaluate.py", "metrics.py", "inference.py", "models", "augment.py"],
}


def source_hash(kind: str) -> str:
    """Hash of the g2a sources that decide what a rule of `kind` computes."""
    digest = hashlib.sha256()
    for entry in RULE_SOURCES[kind]:
        path = PACKAGE_DIR / entry
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for file in files:
            digest.update(str(file.relative_to(PACKAGE_DIR)).encode())
            digest.update(file.read_bytes())
    return digest.hexdigest()[:16]


@dataclass(frozen=True)
class Chain:
    """One progressive chain over the heights of a data set: the method, or one of its ablations.

    `name` is "ours" (the method) or "ablations/<variant>"; a variant may sample every `interval`-th
    height (the paper's Table 7), drop the nearest-neighbour pseudo-labels (Ψ_i = heights 1..i-1 only), or
    override train settings of the stages i >= 2. N_1 (Ground-only) is shared by every chain.
    """

    spec: DatasetSpec
    results: Path
    name: str = MAIN_CHAIN
    interval: int = 1
    nearest_neighbour: bool = True
    train: tuple[tuple[str, Any], ...] = ()  # overrides of the stages i >= 2

    @classmethod
    def from_config(cls, spec: DatasetSpec, results: Path, config: dict[str, Any], name: str = MAIN_CHAIN) -> Chain:
        """The chain called `name` ("ours" or "ablations/<variant>" of the config's `ablations:`)."""
        if name == MAIN_CHAIN:
            return cls(spec, results)
        variant = name.removeprefix("ablations/")
        ablations = config.get("ablations", {})
        if variant not in ablations:
            raise ConfigError(f"no ablation {variant!r} in the config (known: {', '.join(sorted(ablations))})",
                              fix="add it under `ablations:` or pick a known one")
        entry = ablations[variant]
        interval = int(entry.get("interval", 1))
        if not 1 <= interval < len(spec.heights):
            raise ConfigError(
                f"invalid config key ablations.{variant}.interval: {interval} leaves data set {spec.name!r} "
                f"({len(spec.heights)} heights) no chain from the ground view to a flight height",
                fix=f"use an interval from 1 to {len(spec.heights) - 1} (h_1 and every interval-th height after it)",
            )
        return cls(spec, results, name, interval, bool(entry.get("nearest_neighbour", True)),
                   tuple(sorted(entry.get("train", {}).items())))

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
        return settings

    # --- paths ---
    @property
    def root(self) -> Path:
        return self.results / self.spec.name

    def frames(self, list_name: str) -> Path:
        return self.root / "frames" / f"{list_name}.h5"

    def train_frames(self, i: int) -> Path:
        return self.frames(self.height(i).train.name)

    def checkpoint(self, i: int) -> Path:
        if i == 1:  # Ground-only N_1 is the same model in every chain
            return self.root / MAIN_CHAIN / "N1.pt"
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
        """Chain name of an eval CSV's folder below results/<ds>/: '' -> ours, 'ablations/x/' -> ablations/x."""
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

    def eval_targets(self) -> list[tuple[str, float, Path]]:
        """Every evaluation height of the data set and the test sequence, as (sequence, height, frame store)."""
        targets = [(h.sequence, h.height, self.frames(h.eval.name)) for h in self.spec.heights if h.eval is not None]
        if self.spec.test is not None:
            targets.append((self.spec.test.name, float("nan"), self.frames(self.spec.test.name)))
        return targets


def freeze_config(config: dict[str, Any], path: Path) -> Path:
    """Write the effective config (files plus command-line overrides) for the jobs, if it changed."""
    import yaml

    from g2a.io import atomic_path

    plain = json.loads(json.dumps(config, default=str))  # Snakemake hands in dict subclasses
    text = yaml.safe_dump(plain, sort_keys=True)
    if not path.is_file() or path.read_text() != text:
        with atomic_path(path) as tmp:
            tmp.write_text(text)
    return path


def stage_settings_dict(config: dict[str, Any], i: int) -> dict[str, Any]:
    """The effective train settings of stage i: `train:` with `stages.<i>` on top; N_1 trains supervised."""
    settings = {**config.get("train", {}), **config.get("stages", {}).get(str(i), {})}
    if i == 1:
        settings["unlabelled_loss"] = "none"  # Ground-only: height 1's labels alone, no MixView
        settings["init"] = "scratch"
    return settings


@dataclass(frozen=True)
class Baselines:
    """The comparison models of one data set, trained with the same trainer (paper Sec. V, plus an Oracle)."""

    chain: Chain

    @property
    def root(self) -> Path:
        return self.chain.root / "baselines"

    def checkpoint(self, method: str) -> Path:
        if method == "ground_only":  # Ground-only is the chain's N_1
            return self.chain.checkpoint(1)
        return self.root / f"{method}.pt"

    def curve(self, method: str) -> Path:
        return self.root / f"{method}.curve.csv"

    def state(self, method: str) -> Path:
        return self.chain.root / ".state" / "baselines" / f"{method}.state"

    def shard(self, k: int) -> Path:
        """Pseudo-labels of height k made by N_1 (the Pseudo-Labeling baseline labels every height at once)."""
        return self.root / "shards" / f"X{k}_by_N1.h5"

    def eval_csv(self, method: str) -> Path:
        return self.chain.root / f"eval_{method}.csv"

    def producers(self, method: str) -> list[tuple[Path, Path]]:
        """(label shard, the checkpoint that must have made it) of a baseline: N_1 made every shard."""
        return [(shard, self.chain.checkpoint(1)) for _, shard in self.sources(method)[0] if shard]

    def sources(self, method: str) -> tuple[list[tuple[Path, Path | None]], list[Path]]:
        """(labelled sources, unlabelled stores) of a trained baseline."""
        chain = self.chain
        ground = [(chain.train_frames(1), None)]
        flight = range(2, chain.length + 1)
        if method == "pseudo_labeling":  # Lee 2013: N_1's labels of every flight height
            return ground + [(chain.train_frames(k), self.shard(k)) for k in flight], []
        if method == "classmix":  # Olsson et al.: mixing between unlabelled images, EMA teacher
            return ground, [chain.train_frames(k) for k in flight]
        if method == "oracle":  # true labels of every height: the upper bound
            unlabelled = [h for h in chain.heights[1:] if not h.train.labelled]
            if unlabelled:
                raise ConfigError(
                    f"data set {chain.spec.name!r} has no labels for the training frames of "
                    f"{', '.join(h.sequence for h in unlabelled)}, so there is no Oracle",
                    fix="the Oracle needs a fully labelled data set such as AirSim-Drone or the synthetic one",
                )
            return ground + [(chain.train_frames(k), None) for k in flight], []
        raise ConfigError(f"unknown baseline {method!r}", fix=f"use one of {', '.join(BASELINES)}")


def baseline_settings_dict(config: dict[str, Any], method: str) -> dict[str, Any]:
    """`train:` with `baselines.train` and `baselines.<method>` on top; the method fixes the unlabelled loss."""
    baselines = config.get("baselines", {})
    settings = {**config.get("train", {}), "init": "scratch", **baselines.get("train", {}),
                **baselines.get(method, {})}
    settings["unlabelled_loss"] = "classmix" if method == "classmix" else "none"
    return settings
