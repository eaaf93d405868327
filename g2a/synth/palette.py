"""Colours of the street's materials (RGB in 0..1) and helpers to vary them per object."""

from __future__ import annotations

import numpy as np

Colour = tuple[float, float, float]

ASPHALT: Colour = (0.30, 0.30, 0.32)
MARKING_WHITE: Colour = (0.86, 0.86, 0.82)
MARKING_YELLOW: Colour = (0.86, 0.72, 0.20)
CONCRETE: Colour = (0.64, 0.62, 0.57)
PAVING: Colour = (0.58, 0.52, 0.46)
BLOCK_PAVING: Colour = (0.56, 0.38, 0.31)  # red-brown driveway blocks
DIRT: Colour = (0.46, 0.36, 0.25)
GRAVEL: Colour = (0.55, 0.52, 0.47)
LAWN: Colour = (0.30, 0.48, 0.19)
MEADOW: Colour = (0.42, 0.50, 0.24)
HEDGE: Colour = (0.15, 0.33, 0.12)
BARK_BROWN: Colour = (0.33, 0.24, 0.17)
WALLS: tuple[Colour, ...] = (
    (0.86, 0.83, 0.76), (0.78, 0.70, 0.58), (0.62, 0.33, 0.25), (0.70, 0.70, 0.70), (0.88, 0.80, 0.56),
    (0.55, 0.60, 0.66), (0.80, 0.62, 0.50), (0.93, 0.92, 0.90), (0.48, 0.42, 0.38),
)
ROOFS: tuple[Colour, ...] = (
    (0.22, 0.22, 0.24), (0.55, 0.24, 0.16), (0.35, 0.22, 0.16), (0.32, 0.38, 0.36), (0.12, 0.12, 0.14),
    (0.45, 0.30, 0.26),
)
FLAT_ROOFS: tuple[Colour, ...] = ((0.50, 0.50, 0.50), (0.40, 0.40, 0.42), (0.58, 0.56, 0.52))
CARS: tuple[Colour, ...] = (
    (0.90, 0.90, 0.90), (0.07, 0.07, 0.08), (0.66, 0.67, 0.69), (0.38, 0.39, 0.41), (0.62, 0.07, 0.07),
    (0.10, 0.20, 0.52), (0.12, 0.28, 0.18), (0.72, 0.66, 0.52), (0.85, 0.70, 0.10), (0.28, 0.10, 0.30),
)
# painted colours dominate: greys and blacks look like asphalt and roofs from above, so a car seen only
# from the side at 1 m would be recognised by its shape alone, which changes fastest with height
CAR_WEIGHTS = (0.10, 0.06, 0.08, 0.05, 0.18, 0.17, 0.10, 0.06, 0.14, 0.06)
FENCES: tuple[Colour, ...] = ((0.88, 0.87, 0.84), (0.45, 0.32, 0.20), (0.25, 0.26, 0.27), (0.60, 0.48, 0.34))
METAL: tuple[Colour, ...] = ((0.45, 0.46, 0.48), (0.20, 0.30, 0.22), (0.25, 0.25, 0.27))
WOOD_POLE: Colour = (0.36, 0.27, 0.19)
OTHERS: tuple[Colour, ...] = (
    (0.15, 0.38, 0.20), (0.12, 0.22, 0.50), (0.35, 0.36, 0.38), (0.75, 0.12, 0.10), (0.85, 0.70, 0.12),
    (0.50, 0.36, 0.22), (0.85, 0.85, 0.85),
)
LEAVES: tuple[Colour, ...] = (
    (0.20, 0.38, 0.13), (0.26, 0.44, 0.16), (0.17, 0.32, 0.14), (0.32, 0.46, 0.18), (0.22, 0.36, 0.20),
    (0.40, 0.42, 0.16), (0.42, 0.45, 0.18),
)
LEAF_WEIGHTS = (0.24, 0.22, 0.18, 0.14, 0.12, 0.06, 0.04)


def vary(rng: np.random.Generator, base: Colour, amount: float = 0.06) -> Colour:
    """The colour with a brightness and per-channel jitter."""
    scale = 1.0 + rng.uniform(-amount, amount)
    out = np.clip(np.asarray(base) * scale + rng.uniform(-amount, amount, 3) * 0.4, 0.0, 1.0)
    return (float(out[0]), float(out[1]), float(out[2]))


def pick(rng: np.random.Generator, colours: tuple[Colour, ...], weights: tuple[float, ...] | None = None,
         amount: float = 0.06) -> Colour:
    """A varied colour drawn from a palette (optionally weighted)."""
    p = None if weights is None else np.asarray(weights) / np.sum(weights)
    return vary(rng, colours[int(rng.choice(len(colours), p=p))], amount)


def darker(c: Colour, factor: float) -> Colour:
    return (c[0] * factor, c[1] * factor, c[2] * factor)
