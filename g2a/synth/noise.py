"""Tileable value-noise textures (deterministic from a numpy Generator) and a lookup helper."""

from __future__ import annotations

import numpy as np

SIZE = 256  # texture side (a power of two: lookups wrap with a bit mask)


def _upsample_wrap(grid: np.ndarray, size: int) -> np.ndarray:
    """Bilinear upsampling of a periodic (n, n) grid to (size, size)."""
    n = grid.shape[0]
    pos = (np.arange(size) + 0.5) * n / size - 0.5
    i0 = np.floor(pos).astype(np.int64)
    f = (pos - i0).astype(np.float32)
    f = f * f * (3.0 - 2.0 * f)  # smoothstep: no visible grid lines
    a, b = i0 % n, (i0 + 1) % n
    rows = grid[a] * (1 - f)[:, None] + grid[b] * f[:, None]
    return rows[:, a] * (1 - f)[None, :] + rows[:, b] * f[None, :]


def value_noise(rng: np.random.Generator, cells: tuple[int, ...] = (4, 8, 16, 32, 64),
                size: int = SIZE) -> np.ndarray:
    """Fractal value noise, zero mean and unit standard deviation, float32 (size, size), periodic."""
    out = np.zeros((size, size), np.float32)
    for k, n in enumerate(cells):
        out += _upsample_wrap(rng.random((n, n), dtype=np.float32), size) * (0.6 ** k)
    out -= out.mean()
    out /= out.std() + 1e-6
    return out


def sample(tex: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Nearest lookup of a periodic texture at texel coordinates (u, v) (any real values)."""
    mask = tex.shape[0] - 1
    return tex[np.floor(u).astype(np.int64) & mask, np.floor(v).astype(np.int64) & mask]
