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
    """One progressive chain over the heights of a data set."""

    spec: DatasetSpec
    results: Path
    name: str = MAIN_CHAIN

    @property
    def heights(self) -> tuple[HeightSpec, ...]:
        return self.spec.heights

    @property
    def length(self) -> int:
        return len(self.heights)

    def height(self, i: int) -> HeightSpec:
        """h_i (1-based, as in the paper)."""
        if not 1 <= i <= self.length:
            raise ConfigError(
                f"data set {self.spec.name!r} has {self.length} heights, so there is no stage N{i}",
                fix=f"ask for eval_N1.csv … eval_N{self.length}.csv",
            )
        return self.heights[i - 1]

    # --- paths ---
    @property
    def root(self) -> Path:
        return self.results / self.spec.name

    def frames(self, list_name: str) -> Path:
        return self.root / "frames" / f"{list_name}.h5"

    def train_frames(self, i: int) -> Path:
        return self.frames(self.height(i).train.name)

    def checkpoint(self, i: int) -> Path:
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

    # --- what each stage reads ---
    def psi(self, i: int) -> list[tuple[Path, Path | None]]:
        """Ψ_i as (frame store, label shard or None for ground truth)."""
        self.height(i)
        sources: list[tuple[Path, Path | None]] = [(self.train_frames(1), None)]
        sources += [(self.train_frames(k), self.shard(k, k)) for k in range(2, i)]
        if i >= 2:
            sources.append((self.train_frames(i), self.shard(i, i - 1)))
        return sources

    def pseudolabel_outputs(self, i: int) -> dict[str, Path]:
        """What `pseudolabel_i` writes with N_{i-1}: X_i (nearest neighbour) and the refreshed X_{i-1}."""
        outputs = {"nearest": self.shard(i, i - 1)}
        if i - 1 >= 2:
            outputs["refresh"] = self.shard(i - 1, i - 1)
        return outputs

    def eval_targets(self) -> list[tuple[str, float, Path]]:
        """Every evaluation height and the test sequence, as (sequence, height, frame store)."""
        targets = [(h.sequence, h.height, self.frames(h.eval.name)) for h in self.heights if h.eval is not None]
        if self.spec.test is not None:
            targets.append((self.spec.test.name, float("nan"), self.frames(self.spec.test.name)))
        return targets


def freeze_config(config: dict[str, Any], folder: Path) -> Path:
    """Write `config` as YAML under a name that is its hash (once) and return the path."""
    import yaml

    from g2a.provenance import config_hash

    path = folder / f"config-{config_hash(config)[:16]}.yaml"
    if not path.is_file():
        from g2a.io import atomic_path

        with atomic_path(path) as tmp:
            plain = json.loads(json.dumps(config, default=str))  # Snakemake hands in dict subclasses
            tmp.write_text(yaml.safe_dump(plain, sort_keys=True))
    return path


def stage_settings_dict(config: dict[str, Any], i: int) -> dict[str, Any]:
    """The effective train settings of stage i: `train:` with `stages.<i>` on top; N_1 trains supervised."""
    settings = {**config.get("train", {}), **config.get("stages", {}).get(str(i), {})}
    if i == 1:
        settings["unlabelled_loss"] = "none"  # Ground-only: height 1's labels alone, no MixView
        settings["init"] = "scratch"
    return settings
