"""Training-time augmentation on batches of tensors: colour jitter, horizontal flip, normalisation."""

from __future__ import annotations

import torch

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
_GRAY = (0.299, 0.587, 0.114)


def to_float(images_u8: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 -> (B, 3, H, W) float32 in [0, 1]."""
    return images_u8.permute(0, 3, 1, 2).float().div_(255.0)


def normalize(images: torch.Tensor) -> torch.Tensor:
    """ImageNet normalisation of (B, 3, H, W) images in [0, 1], channels_last for speed."""
    mean = images.new_tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = images.new_tensor(IMAGENET_STD).view(1, 3, 1, 1)
    return ((images - mean) / std).contiguous(memory_format=torch.channels_last)


def _grayscale(images: torch.Tensor) -> torch.Tensor:
    weights = images.new_tensor(_GRAY).view(1, 3, 1, 1)
    return (images * weights).sum(dim=1, keepdim=True)


def _factors(batch: int, strength: float, generator: torch.Generator, device: torch.device) -> torch.Tensor:
    low, high = max(0.0, 1.0 - strength), 1.0 + strength
    u = torch.rand(batch, generator=generator)
    return (low + (high - low) * u).to(device).view(batch, 1, 1, 1)


def color_jitter(
    images: torch.Tensor, brightness: float, contrast: float, saturation: float, generator: torch.Generator
) -> torch.Tensor:
    """Per-sample random brightness, contrast and saturation (torchvision ColorJitter factors), in [0, 1]."""
    batch, device = images.shape[0], images.device
    out = images
    if brightness > 0:
        out = out * _factors(batch, brightness, generator, device)
    if contrast > 0:
        mean = _grayscale(out).mean(dim=(2, 3), keepdim=True)
        factor = _factors(batch, contrast, generator, device)
        out = factor * out + (1 - factor) * mean
    if saturation > 0:
        factor = _factors(batch, saturation, generator, device)
        out = factor * out + (1 - factor) * _grayscale(out)
    return out.clamp_(0.0, 1.0)


def random_hflip(
    images: torch.Tensor, labels: torch.Tensor | None, generator: torch.Generator
) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Flip each sample horizontally with probability 1/2 (labels follow their images)."""
    flip = (torch.rand(images.shape[0], generator=generator) < 0.5).to(images.device)
    images = torch.where(flip.view(-1, 1, 1, 1), images.flip(-1), images)
    if labels is not None:
        labels = torch.where(flip.view(-1, 1, 1), labels.flip(-1), labels)
    return images, labels


def gaussian_blur(images: torch.Tensor, generator: torch.Generator, probability: float = 0.5,
                  sigma: tuple[float, float] = (0.1, 2.0), kernel: int = 5) -> torch.Tensor:
    """Blur each sample with probability `probability`, sigma uniform in `sigma` (ClassMix's strong aug)."""
    batch, channels = images.shape[:2]
    apply = torch.rand(batch, generator=generator) < probability
    sigmas = sigma[0] + (sigma[1] - sigma[0]) * torch.rand(batch, generator=generator)
    offsets = torch.arange(kernel, dtype=torch.float32) - (kernel - 1) / 2
    weights = torch.exp(-(offsets.view(1, -1) ** 2) / (2 * sigmas.view(-1, 1) ** 2))
    weights = weights / weights.sum(dim=1, keepdim=True)
    identity = torch.zeros(kernel)
    identity[kernel // 2] = 1.0
    weights = torch.where(apply.view(-1, 1), weights, identity).to(images.device, images.dtype)
    # separable blur as a grouped convolution: one 1-D kernel per (sample, channel)
    per_channel = weights.repeat_interleave(channels, dim=0)
    flat = images.reshape(1, batch * channels, *images.shape[2:])
    pad = kernel // 2
    flat = torch.nn.functional.pad(flat, (pad, pad, 0, 0), mode="reflect")
    flat = torch.nn.functional.conv2d(flat, per_channel.view(-1, 1, 1, kernel), groups=batch * channels)
    flat = torch.nn.functional.pad(flat, (0, 0, pad, pad), mode="reflect")
    flat = torch.nn.functional.conv2d(flat, per_channel.view(-1, 1, kernel, 1), groups=batch * channels)
    return flat.view_as(images)
