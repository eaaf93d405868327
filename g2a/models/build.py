"""DeepLabV3+ (segmentation_models_pytorch) builder, local weights loading and padded forward passes.

Config keys named in messages: model.encoder, model.encoder_weights, model.output_stride, model.weights_file.
"""

from __future__ import annotations

import difflib
import logging
from dataclasses import dataclass
from pathlib import Path

import segmentation_models_pytorch as smp
import timm
import torch
import torch.nn.functional as F
from torch import nn
from torch.nn.parallel import DistributedDataParallel

from g2a.errors import ConfigError
from g2a.models.checkpoint import read_weights_file

log = logging.getLogger(__name__)

DEFAULT_ENCODER = "tu-mobilenetv3_small_100"
EXAMPLE_ENCODERS: tuple[str, ...] = (
    "tu-mobilenetv3_small_100", "mobilenet_v2", "efficientnet-b0", "resnet18", "resnet50", "resnet101",
)
OUTPUT_STRIDES: tuple[int, ...] = (8, 16)
HEAD_PREFIX = "segmentation_head."
_MODEL_PREFIXES: tuple[str, ...] = ("decoder.", HEAD_PREFIX)
_SHOWN = 3  # key names shown in messages


def _check_encoder(encoder: str) -> None:
    """ConfigError unless smp knows `encoder` (an smp encoder, or 'tu-<timm model>')."""
    if encoder.startswith("tu-"):
        if timm.is_model(encoder[3:]):
            return
        candidates = ["tu-" + name for name in timm.list_models()]
    else:
        candidates = list(smp.encoders.get_encoder_names())
        if encoder in candidates:
            return
    close = difflib.get_close_matches(encoder, candidates, n=3, cutoff=0.6)
    hint = f"did you mean {', '.join(close)}? " if close else ""
    raise ConfigError(
        f"unknown encoder {encoder!r} (key model.encoder)",
        fix=f"{hint}use an smp encoder such as {', '.join(EXAMPLE_ENCODERS)}, or any timm model as "
            "'tu-<timm name>'",
    )


def _construct(num_classes: int, encoder: str, encoder_weights: str | None, output_stride: int,
               decoder_channels: int) -> nn.Module:
    # smp's timm-universal ('tu-') encoders take True for "timm's default pretrained weights" (the tag, e.g.
    # '.lamb_in1k', goes in the encoder name) and warn about any string
    weights: str | bool | None = True if encoder.startswith("tu-") and encoder_weights else encoder_weights
    try:
        return smp.DeepLabV3Plus(encoder_name=encoder, encoder_weights=weights, classes=num_classes,
                                 encoder_output_stride=output_stride, decoder_channels=decoder_channels)
    except OSError as error:  # no network / model hub unreachable (huggingface_hub errors are OSErrors)
        raise ConfigError(
            f"could not fetch encoder_weights {encoder_weights!r} for encoder {encoder!r} from the model hub "
            f"(no network access?): {type(error).__name__}",
            fix="set `encoder_weights: null` (random init) or give a local `weights_file`",
        ) from None
    except KeyError as error:  # smp: "Wrong pretrained weights `x` for encoder `y`. Available options ..."
        raise ConfigError(f"invalid encoder_weights for encoder {encoder!r}: {error.args[0]}",
                          fix="use one of the listed options, or `encoder_weights: null`") from None
    except (RuntimeError, ValueError, AttributeError) as error:
        raise ConfigError(f"smp cannot build DeepLabV3+ with encoder {encoder!r}: {error}",
                          fix="pick another encoder (key model.encoder)") from None


def build_model(num_classes: int, encoder: str = DEFAULT_ENCODER, encoder_weights: str | None = None,
                output_stride: int = 16, weights_file: str | Path | None = None,
                channels_last: bool = True, decoder_channels: int = 256) -> nn.Module:
    """A DeepLabV3+ (smp) with `num_classes` outputs, on the CPU, in training mode.

    - encoder_weights=None (default) works offline (random init); "imagenet" etc. are fetched by smp
      (network needed: ConfigError when that fails). For 'tu-<timm name>' encoders any value means timm's
      default pretrained weights of that model (choose a tag in the name: 'tu-resnet50.a1_in1k').
    - weights_file: a local .safetensors or .pth/.pt state dict (or a g2a checkpoint) of the whole model or of
      the encoder only; see `load_weights`.
    - decoder_channels: width of the ASPP and decoder (smp's and the paper's 256, also the CPU default).
    - channels_last: store the weights in channels_last memory format (faster convolutions on CPU and GPU);
      `forward_padded` converts inputs to match.
    Call it through `forward_padded` for inputs whose sides are not multiples of the output stride.
    """
    if num_classes < 1:
        raise ConfigError(f"num_classes must be >= 1, got {num_classes}",
                          fix="give the data set's number of classes (its palette's length)")
    if output_stride not in OUTPUT_STRIDES:
        raise ConfigError(f"output_stride {output_stride} is not supported by DeepLabV3+ "
                          "(key model.output_stride)", fix="use 8 or 16")
    if decoder_channels < 8 or decoder_channels % 8:
        raise ConfigError(f"decoder_channels must be a multiple of 8 (at least 8), got {decoder_channels} "
                          "(key model.decoder_channels)", fix="use e.g. 256 (the paper) or 128")
    _check_encoder(encoder)
    model = _construct(num_classes, encoder, encoder_weights, output_stride, decoder_channels)
    if weights_file is not None:
        report = load_weights(model, weights_file)
        level = logging.WARNING if report.skipped else logging.INFO
        log.log(level, "%s", report.summary())
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    return model


@dataclass(frozen=True)
class WeightsReport:
    """What `load_weights` did."""

    path: Path
    kind: str  # "model", "encoder" (keys with or without the "encoder." prefix) or "backbone" (raw timm)
    loaded: int  # tensors copied into the model
    skipped: tuple[str, ...]  # model keys left at their initial values (segmentation head of another shape)
    ignored: tuple[str, ...]  # file keys the model has no use for (a raw timm backbone's classifier)

    def summary(self) -> str:
        text = f"{self.path}: loaded {self.loaded} tensors ({self.kind} weights)"
        if self.skipped:
            text += (f"; skipped {len(self.skipped)} segmentation-head tensors of another shape "
                     f"(other class count), left at random init: {', '.join(self.skipped)}")
        if self.ignored:
            text += f"; ignored {len(self.ignored)} unused tensors ({_names(self.ignored)})"
        return text


# the classifier of an ImageNet network, which smp's encoders delete (resnet: fc, mobilenet: classifier,
# efficientnet: _fc, timm: head / classifier / last_linear): a file of the whole network loads into the encoder
CLASSIFIER_PREFIXES = ("fc.", "classifier.", "_fc.", "head.", "last_linear.")


def _names(keys: list[str] | tuple[str, ...] | set[str]) -> str:
    keys = sorted(keys)
    more = f", ... (+{len(keys) - _SHOWN})" if len(keys) > _SHOWN else ""
    return ", ".join(keys[:_SHOWN]) + more


def _strip(state: dict[str, torch.Tensor], prefix: str) -> dict[str, torch.Tensor]:
    return {key[len(prefix):]: value for key, value in state.items()}


def _locate(state: dict[str, torch.Tensor], model: nn.Module) -> tuple[str, str, dict[str, torch.Tensor]]:
    """(kind, prefix in the model's state dict, state with keys relative to that prefix)."""
    if all(key.startswith("module.") for key in state):  # saved from DataParallel / DDP
        state = _strip(state, "module.")
    if any(key.startswith(_MODEL_PREFIXES) for key in state):
        return "model", "", state
    if all(key.startswith("encoder.") for key in state):
        return "encoder", "encoder.", _strip(state, "encoder.")
    encoder_keys = set(model.encoder.state_dict())
    backbone = getattr(model.encoder, "model", None)  # smp's timm-universal encoder wraps a timm model
    backbone_keys = set(backbone.state_dict()) if isinstance(backbone, nn.Module) else set()
    in_encoder, in_backbone = len(encoder_keys & set(state)), len(backbone_keys & set(state))
    if in_encoder >= in_backbone and in_encoder > 0:
        return "encoder", "encoder.", state
    if in_backbone > 0:
        return "backbone", "encoder.model.", state
    return "unknown", "", state


def load_weights(model: nn.Module, path: str | Path) -> WeightsReport:
    """Copy a local weights file into `model` with strict checks; return what was loaded.

    The file holds the whole model (keys 'encoder.', 'decoder.', 'segmentation_head.'), or the encoder only
    (keys with or without the 'encoder.' prefix; an ImageNet classification network's own file, such as
    torchvision's resnet101, whose classifier tensors are ignored), or, for 'tu-' encoders, a raw timm backbone
    (classifier ignored too). Every tensor of the target part must be present with the right shape,
    else ConfigError; the one exception is a segmentation head of another shape (weights trained with
    another class count), which is skipped and reported.
    """
    path = Path(path)
    kind, prefix, state = _locate(read_weights_file(path), model)
    fix = "give the state dict of this model (same encoder and output stride) or of its encoder"
    if kind == "unknown":
        raise ConfigError(f"weights file matches neither the model nor its encoder (first keys: "
                          f"{_names(list(state))}) (key model.weights_file)", path=path, fix=fix)
    current = model.state_dict()
    target = {key[len(prefix):]: value for key, value in current.items() if key.startswith(prefix)}
    missing = {key for key in target if key not in state and not key.endswith("num_batches_tracked")}
    unexpected = set(state) - set(target)
    if missing:
        raise ConfigError(f"weights file lacks {len(missing)} of the {len(target)} {kind} tensors "
                          f"({_names(missing)}) (key model.weights_file)", path=path, fix=fix)
    if kind == "encoder" and unexpected and all(key.startswith(CLASSIFIER_PREFIXES) for key in unexpected):
        kind = "classification network"  # e.g. torchvision's resnet101 .pth: smp drops its classifier too
    if unexpected and kind not in ("backbone", "classification network"):
        raise ConfigError(f"weights file has {len(unexpected)} tensors the {kind} does not have "
                          f"({_names(unexpected)}) (key model.weights_file)", path=path, fix=fix)
    skipped, merged = [], dict(current)
    for key, value in state.items():
        if key not in target:
            continue
        if value.shape != target[key].shape:
            if kind == "model" and key.startswith(HEAD_PREFIX):
                skipped.append(key)
                continue
            raise ConfigError(f"weights file tensor {key!r} has shape {tuple(value.shape)}, the model's has "
                              f"{tuple(target[key].shape)} (key model.weights_file)", path=path, fix=fix)
        merged[prefix + key] = value
    model.load_state_dict(merged, strict=True)
    loaded = len(state) - len(unexpected) - len(skipped)
    return WeightsReport(path=path, kind=kind, loaded=loaded, skipped=tuple(sorted(skipped)),
                         ignored=tuple(sorted(unexpected)))


def required_multiple(model: nn.Module) -> int:
    """The multiple that smp requires of the input's height and width (the encoder's output stride)."""
    if isinstance(model, DistributedDataParallel):  # the wrapper hides the network's attributes
        model = model.module
    encoder = getattr(model, "encoder", None)
    stride = getattr(encoder, "output_stride", None)
    return int(stride) if isinstance(stride, int) and stride > 0 else 32


def _is_channels_last(model: nn.Module) -> bool:
    for module in model.modules():
        if isinstance(module, nn.Conv2d):
            weight = module.weight
            nhwc, nchw = weight.is_contiguous(memory_format=torch.channels_last), weight.is_contiguous()
            if nhwc != nchw:  # 1x1 kernels are both: look further
                return nhwc
    return False


def forward_padded(model: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """model(x) for a (B, C, H, W) input of any H, W: pad bottom/right to the required multiple, crop back.

    Padding reflects the image (replicate where the image is too small to reflect). Inputs are converted to
    the model's memory format (channels_last when built so).
    """
    if x.ndim != 4:
        raise ValueError(f"expected a (B, C, H, W) batch, got shape {tuple(x.shape)}")
    height, width = x.shape[-2:]
    multiple = required_multiple(model)
    pad_h, pad_w = -height % multiple, -width % multiple
    if pad_h or pad_w:
        mode = "reflect" if pad_h < height and pad_w < width else "replicate"
        x = F.pad(x, (0, pad_w, 0, pad_h), mode=mode)
    if _is_channels_last(model):
        x = x.contiguous(memory_format=torch.channels_last)
    logits = model(x)
    return logits[..., :height, :width] if (pad_h or pad_w) else logits
