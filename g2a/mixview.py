"""MixView (the paper's equation, Sec. III-C) and ClassMix (Olsson et al. 2021), sharing one class mask.

MixView((x, y_hat), (x_i, y_tilde_i)):
    x'_i = m * x_i + (1 - m) * x
    y'_i = m * y_tilde_i + (1 - m) * y_hat
with (x, y_hat) drawn from Psi_i (labelled / pseudo-labelled heights), x_i from U_i, y_tilde_i = N_i(x_i) the
online (argmax) prediction of the model being trained, and m the pixels of half of the classes of y_tilde_i,
chosen at random (ClassMix's mask: floor(n / 2) of the n classes present).

The mixing is exact selection (torch.where), so ignore pixels of y_hat outside the mask stay ignore.
"""

from __future__ import annotations

from typing import Literal

import torch

MixVariant = Literal["paper", "public_code"]
VARIANTS: tuple[str, ...] = ("paper", "public_code")


def _check_label(label: torch.Tensor, name: str) -> None:
    if label.ndim != 3:
        raise ValueError(f"{name} must be (B, H, W), got shape {tuple(label.shape)}")
    if label.dtype.is_floating_point or label.dtype == torch.bool:
        raise ValueError(f"{name} must hold integer class ids, got dtype {label.dtype}")


def _check_pair(x: torch.Tensor, y: torch.Tensor, name: str) -> None:
    _check_label(y, f"{name} labels")
    if x.ndim != 4 or x.shape[0] != y.shape[0] or x.shape[2:] != y.shape[1:]:
        raise ValueError(f"{name} images {tuple(x.shape)} do not match labels {tuple(y.shape)}: "
                         "expected (B, C, H, W) and (B, H, W)")


def class_mix_mask(label: torch.Tensor, ignore_index: int | None, generator: torch.Generator) -> torch.Tensor:
    """Boolean (B, H, W) mask: per sample, the pixels of floor(n/2) of the n classes present in `label`.

    The classes of each sample (ignore excluded, sorted by torch.unique) are permuted with
    `torch.randperm(n, generator=generator)` on the CPU, so a seeded CPU generator gives the same masks on
    every device. Samples are drawn independently, in batch order. A sample with n <= 1 gets an empty mask.
    """
    _check_label(label, "label")
    if generator.device.type != "cpu":
        raise ValueError("class_mix_mask needs a CPU torch.Generator (for device-independent determinism)")
    mask = torch.zeros(label.shape, dtype=torch.bool, device=label.device)
    for b in range(label.shape[0]):
        classes = torch.unique(label[b])
        if ignore_index is not None:
            classes = classes[classes != ignore_index]
        n = int(classes.numel())
        order = torch.randperm(n, generator=generator, device="cpu")
        chosen = classes[order[: n // 2].to(classes.device)]
        if chosen.numel() > 0:
            mask[b] = torch.isin(label[b], chosen)
    return mask


def apply_mask(mask: torch.Tensor, inside: torch.Tensor, outside: torch.Tensor) -> torch.Tensor:
    """`inside` where mask, else `outside` (mask (B, H, W); tensors (B, H, W) or (B, C, H, W))."""
    if inside.shape != outside.shape:
        raise ValueError(f"cannot mix tensors of shapes {tuple(inside.shape)} and {tuple(outside.shape)}")
    if mask.dtype != torch.bool:
        raise ValueError(f"the mix mask must be bool, got {mask.dtype}")
    if inside.ndim == mask.ndim + 1:
        mask = mask.unsqueeze(1)
    if mask.ndim != inside.ndim or mask.shape[0] != inside.shape[0] or mask.shape[2:] != inside.shape[2:]:
        raise ValueError(f"mask {tuple(mask.shape)} does not fit tensors {tuple(inside.shape)}")
    return torch.where(mask, inside, outside)


def mixview(x_lab: torch.Tensor, y_lab: torch.Tensor, x_unl: torch.Tensor, y_unl_online: torch.Tensor,
            ignore_index: int | None, generator: torch.Generator,
            variant: MixVariant = "paper") -> tuple[torch.Tensor, torch.Tensor]:
    """MixView of a labelled batch (x, y_hat) from Psi_i and an unlabelled batch x_i, y_tilde_i = N_i(x_i).

    Images (B, C, H, W) float, labels (B, H, W) integer; the mask m comes from `y_unl_online`'s classes.
    - variant "paper" (default, the paper's equation): x' = m*x_i + (1-m)*x, y' = m*y_tilde_i + (1-m)*y_hat.
    - variant "public_code": what the authors' public code does, kept for an ablation: the same mask (from
      y_tilde_i's classes) but filled with the labelled sample, x' = m*x + (1-m)*x_i,
      y' = m*y_hat + (1-m)*y_tilde_i.
    Returns (x_mix, y_mix).
    """
    _check_pair(x_lab, y_lab, "labelled")
    _check_pair(x_unl, y_unl_online, "unlabelled")
    if x_lab.shape != x_unl.shape:
        raise ValueError(f"labelled images {tuple(x_lab.shape)} and unlabelled images {tuple(x_unl.shape)} "
                         "must have the same shape")
    if variant not in VARIANTS:
        raise ValueError(f"unknown MixView variant {variant!r} (known: {', '.join(VARIANTS)})")
    mask = class_mix_mask(y_unl_online, ignore_index, generator)
    if variant == "paper":
        return apply_mask(mask, x_unl, x_lab), apply_mask(mask, y_unl_online.to(y_lab.dtype), y_lab)
    return apply_mask(mask, x_lab, x_unl), apply_mask(mask, y_lab, y_unl_online.to(y_lab.dtype))


def classmix(x_a: torch.Tensor, x_b: torch.Tensor, y_a: torch.Tensor, y_b: torch.Tensor,
             ignore_index: int | None, generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """ClassMix (Olsson et al.): mask from y_a's classes (the teacher's argmax of A), mask*A + (1-mask)*B.

    Targets are mixed the same way. To mix other per-pixel maps (e.g. teacher confidences) with the same
    mask, call `class_mix_mask` and `apply_mask` directly. Returns (x_mix, y_mix).
    """
    _check_pair(x_a, y_a, "A")
    _check_pair(x_b, y_b, "B")
    if x_a.shape != x_b.shape:
        raise ValueError(f"images A {tuple(x_a.shape)} and B {tuple(x_b.shape)} must have the same shape")
    mask = class_mix_mask(y_a, ignore_index, generator)
    return apply_mask(mask, x_a, x_b), apply_mask(mask, y_a, y_b.to(y_a.dtype))
