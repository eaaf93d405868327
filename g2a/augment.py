"""Training-time augmentation on batches of tensors: colour jitter, horizontal flip, random scale, normalisation."""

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
    """Per-sample random brightness, contrast and saturation, each factor uniform in [1 - s, 1 + s] as in
    torchvision's ColorJitter (no hue, as the public code's (0.5, 0.5, 0.5)); unlike it, applied in this fixed
    order and clipped to [0, 1] once, at the end (ColorJitter draws an order per call and clips after each)."""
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


def random_scale(images: torch.Tensor, labels: torch.Tensor, scale: tuple[float, float], ignore_index: int,
                 generator: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Resize each sample by a factor uniform in `scale`, then crop (above 1) or pad (below 1) it back to its size.

    The crop or the paste sits at a random offset; padding is the ImageNet mean colour (0 once normalised) and
    `ignore_index`, so it adds no labelled pixels. Below 1 objects appear smaller, as seen from higher up.
    `scale` (1, 1) returns the batch unchanged and draws nothing from `generator`.
    """
    low, high = scale
    if low == high == 1.0:
        return images, labels
    batch, channels, height, width = images.shape
    factors = low + (high - low) * torch.rand(batch, generator=generator)
    offsets = torch.rand(batch, 2, generator=generator)
    mean = images.new_tensor(IMAGENET_MEAN).view(3, 1, 1)
    out_images = mean.expand(batch, channels, height, width).clone()
    out_labels = labels.new_full(labels.shape, ignore_index)
    for k in range(batch):
        size = (max(1, round(height * float(factors[k]))), max(1, round(width * float(factors[k]))))
        image = torch.nn.functional.interpolate(images[k:k + 1], size=size, mode="bilinear", align_corners=False,
                                                antialias=size[0] < height)[0]
        label = torch.nn.functional.interpolate(labels[k:k + 1, None].float(), size=size, mode="nearest")[0, 0]
        (src_y, dst_y, rows), (src_x, dst_x, cols) = (
            _window(size[0], height, float(offsets[k, 0])), _window(size[1], width, float(offsets[k, 1])))
        out_images[k, :, dst_y:dst_y + rows, dst_x:dst_x + cols] = image[:, src_y:src_y + rows, src_x:src_x + cols]
        out_labels[k, dst_y:dst_y + rows, dst_x:dst_x + cols] = label[src_y:src_y + rows, src_x:src_x + cols].long()
    return out_images, out_labels


def _window(resized: int, frame: int, offset: float) -> tuple[int, int, int]:
    """(start in the resized sample, start in the frame, length) of the part of a resized side that is kept."""
    if resized >= frame:
        return int(offset * (resized - frame + 1)), 0, frame
    return 0, int(offset * (frame - resized + 1)), resized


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
