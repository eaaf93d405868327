"""Label maps rendered in memory along a world's route (no files): the generator's statistics by height."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from g2a.data.shares import pixel_shares
from g2a.synth.camera import route_pose
from g2a.synth.classes import NUM_CLASSES
from g2a.synth.render import Renderer
from g2a.synth.world import World


def route_labels(seed: int, world_id: int, size: tuple[int, int], heights: Sequence[float],
                 frames: Sequence[int]) -> np.ndarray:
    """Labels (heights, frames, H, W) of frames k of the route of world `world_id`, at every height."""
    world = World(seed, world_id)
    renderer = Renderer(world, *size)
    out = np.empty((len(heights), len(frames), *size), np.uint8)
    for j, k in enumerate(frames):  # frame-major: the tiles near frame k stay cached for every height
        for i, h in enumerate(heights):
            out[i, j] = renderer.render(route_pose(world.params, k, h), np.random.default_rng(k))[1]
    return out


def class_shares(labels: np.ndarray) -> np.ndarray:
    """Pixel share of each class among the labelled pixels."""
    return pixel_shares(np.bincount(labels.ravel(), minlength=NUM_CLASSES), NUM_CLASSES)[0]
