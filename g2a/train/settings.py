"""Hyperparameters of one training stage, as one typed record built from the config."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from g2a.errors import ConfigError

UNLABELLED_LOSSES = ("mixview", "mixview_public", "classmix", "none")
INITS = ("scratch", "warm")
MIXVIEW_TEACHERS = ("online", "ema")
AMP_MODES = ("bf16", "fp16")  # mixed precision on CUDA (g2a.device.resolve_precision); null: fp32


@dataclass(frozen=True)
class ModelSettings:
    """The segmentation network (DeepLabV3+) and its initial weights."""

    encoder: str = "tu-mobilenetv3_small_100"
    encoder_weights: str | None = None  # None works offline; "imagenet" needs the network
    weights_file: str | None = None  # local state dict / safetensors (whole model or encoder)
    output_stride: int = 16
    decoder_channels: int = 256  # DeepLabV3+ ASPP/decoder width (smp's default and the paper's: 256)


@dataclass(frozen=True)
class StageSettings:
    """Everything that decides what one stage's training computes (its hash keys the checkpoint)."""

    iterations: int = 400
    batch_labelled: int = 8
    batch_unlabelled: int = 8
    lr: float = 0.01
    momentum: float = 0.9
    weight_decay: float = 1e-4
    poly_power: float = 0.9
    color_jitter: tuple[float, float, float] = (0.5, 0.5, 0.5)
    hflip: bool = True
    # labelled samples resized by a factor uniform in [low, high], cropped or padded back (beyond the paper);
    # (1, 1): off, as in the paper's code
    scale: tuple[float, float] = (1.0, 1.0)
    unlabelled_loss: str = "mixview"  # mixview (paper eq.), mixview_public (public code), classmix, none
    init: str = "scratch"  # scratch (paper) or warm (start from N_{i-1})
    # who predicts MixView's ỹ_i: the model being trained (online, the paper) or an EMA of it (mean teacher)
    mixview_teacher: str = "online"
    ema_decay: float = 0.99  # the EMA teacher's decay (ClassMix; MixView with mixview_teacher: ema)
    confidence: float = 0.968  # ClassMix: pixels whose teacher confidence counts toward the weight
    seed: int = 0
    checkpoint_every: int = 50  # iterations between resumable-state saves
    # mixed precision on CUDA (None: fp32); ignored on the CPU. Part of the hash: on a GPU it changes the weights
    amp: str | None = None
    # processes training the stage together (DistributedDataParallel under torchrun, one GPU each); the
    # batches above stay global: each process trains on batch / processes of them
    processes: int = 1

    def __post_init__(self) -> None:
        if self.unlabelled_loss not in UNLABELLED_LOSSES:
            raise ConfigError(f"train.unlabelled_loss is {self.unlabelled_loss!r}",
                              fix=f"use one of {', '.join(UNLABELLED_LOSSES)}")
        if self.init not in INITS:
            raise ConfigError(f"train.init is {self.init!r}", fix=f"use one of {', '.join(INITS)}")
        if self.mixview_teacher not in MIXVIEW_TEACHERS:
            raise ConfigError(f"train.mixview_teacher is {self.mixview_teacher!r}",
                              fix=f"use one of {', '.join(MIXVIEW_TEACHERS)}")
        if self.amp is not None and self.amp not in AMP_MODES:
            raise ConfigError(f"train.amp is {self.amp!r}", fix="use null (fp32), bf16 or fp16")
        for key in ("iterations", "batch_labelled", "checkpoint_every", "processes"):
            if getattr(self, key) < 1:
                raise ConfigError(f"train.{key} must be at least 1 (got {getattr(self, key)})",
                                  fix=f"set {key} to 1 or more where it is given (the config or --settings)")
        if not 0 < self.scale[0] <= self.scale[1]:
            raise ConfigError(f"train.scale is {list(self.scale)}", fix="use [low, high] with 0 < low <= high, "
                              "e.g. [0.5, 1.0] (zoom out up to half size) or [1.0, 1.0] (off)")
        if self.lr <= 0:
            raise ConfigError(f"train.lr must be positive (got {self.lr})",
                              fix="set lr above 0 where it is given (the config or --settings), e.g. 0.01")
        if self.unlabelled_loss != "none" and self.batch_unlabelled < 1:
            raise ConfigError("train.batch_unlabelled must be at least 1 when an unlabelled loss is used",
                              fix="set batch_unlabelled to 1 or more, or unlabelled_loss: none")
        self._check_shares()

    def batches(self) -> dict[str, int]:
        """The global batch sizes this stage trains with, by key."""
        batches = {"batch_labelled": self.batch_labelled}
        if self.uses_unlabelled:
            batches["batch_unlabelled"] = self.batch_unlabelled
        return batches

    @property
    def images_per_step(self) -> int:
        """Images of one forward pass (the labelled batch and the mixed samples go through the model together)."""
        return sum(self.batches().values())

    def _check_shares(self) -> None:
        """Each of the `processes` ranks trains on an equal, disjoint share of every batch, and BatchNorm (the
        decoder's image-pooling branch normalises one value per image and channel) needs two images or more."""
        if self.images_per_step < 2:
            raise ConfigError(f"train.batch_labelled is {self.batch_labelled} and no unlabelled batch goes with it: "
                              "BatchNorm layers need two images or more a forward pass in training",
                              fix="set train.batch_labelled to 2 or more")
        for key, batch in self.batches().items():
            if batch % self.processes:
                raise ConfigError(f"train.{key} ({batch}) is not a multiple of train.processes ({self.processes})",
                                  fix="make every batch a multiple of the process count (the batch is global)")

    @property
    def uses_unlabelled(self) -> bool:
        return self.unlabelled_loss != "none"

    @property
    def uses_mixview(self) -> bool:
        """MixView, as the paper's equation or as the public code."""
        return self.unlabelled_loss in ("mixview", "mixview_public")

    @property
    def uses_teacher(self) -> bool:
        """Whether the stage keeps an EMA teacher: ClassMix always, MixView with mixview_teacher: ema."""
        return self.unlabelled_loss == "classmix" or (self.uses_mixview and self.mixview_teacher == "ema")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    def decisive_dict(self) -> dict[str, Any]:
        """The settings that decide what the stage computes: `to_dict` without those its unlabelled loss never
        reads (a supervised stage has no unlabelled batch, teacher or ClassMix threshold) and without
        `checkpoint_every` (a resumed stage equals an uninterrupted one), so changing them retrains nothing."""
        unused = {"checkpoint_every"}
        if not self.uses_unlabelled:
            unused |= {"batch_unlabelled", "mixview_teacher", "ema_decay", "confidence"}
        elif self.uses_mixview:
            unused |= {"confidence"} | (set() if self.uses_teacher else {"ema_decay"})
        else:  # ClassMix: its own EMA teacher and confidence weight
            unused |= {"mixview_teacher"}
        return {key: value for key, value in self.to_dict().items() if key not in unused}


def _build(cls: type, values: dict[str, Any], where: str) -> Any:
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(values) - names)
    if unknown:
        raise ConfigError(f"unknown key(s) {', '.join(f'{where}.{k}' for k in unknown)}",
                          fix=f"known keys: {', '.join(sorted(names))}")
    values = dict(values)
    types = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    for key, value in values.items():
        if not _has_type(value, types[key]):
            raise ConfigError(f"{where}.{key} is {value!r}, not {_TYPE_WORDS.get(types[key], types[key])}",
                              fix=f"give {where}.{key} a value of that kind (the config's schema lists each)")
        if types[key] == "int":
            values[key] = int(value)  # 2400.0, which JSON schema takes for an integer, as 2400
    for key in ("color_jitter", "scale"):
        if key in values:
            values[key] = tuple(float(v) for v in values[key])
    return cls(**values)


_TYPE_WORDS = {"int": "a whole number", "float": "a number", "bool": "true or false", "str": "a string",
               "str | None": "a string or null", "tuple[float, float]": "a list of 2 numbers",
               "tuple[float, float, float]": "a list of 3 numbers"}


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _has_type(value: Any, annotation: str) -> bool:
    """Whether a settings value (from the config or a job's --settings JSON) is of its field's type: the
    string "false" for a flag, or "100" for a count, would otherwise be taken as they are."""
    if annotation.startswith("tuple["):
        return (isinstance(value, list | tuple) and len(value) == annotation.count("float")
                and all(_is_number(v) for v in value))
    checks = {"int": lambda v: _is_number(v) and float(v).is_integer(), "float": _is_number,
              "bool": lambda v: isinstance(v, bool), "str": lambda v: isinstance(v, str),
              "str | None": lambda v: v is None or isinstance(v, str)}
    return checks[annotation](value)


def model_settings(values: dict[str, Any] | None) -> ModelSettings:
    """ModelSettings from the config's `model:` mapping."""
    return _build(ModelSettings, values or {}, "model")


def stage_settings(values: dict[str, Any] | None, **overrides: Any) -> StageSettings:
    """StageSettings from a `train:`-shaped mapping, with keyword overrides applied last."""
    merged = {**(values or {}), **overrides}
    return _build(StageSettings, merged, "train")
