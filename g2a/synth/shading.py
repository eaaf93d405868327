"""Surface colours of hit points: textures (windows, leaves, car glass, ...), sunlight, sky and haze.

Everything works on flat arrays of the visible points of many primitives at once (deferred shading).
"""

from __future__ import annotations

import numpy as np

from g2a.synth.geometry import (
    BARK,
    BOX,
    BRICK,
    CAR_BODY,
    CAR_CABIN,
    CYLINDER,
    FENCE_SLATS,
    GLASS,
    LAMP,
    LEAF,
    ROOF,
    WALL,
    Primitives,
)
from g2a.synth.noise import sample

CAR_GLASS = np.asarray((0.09, 0.11, 0.14))  # tinted car windows, from the side and from above

AMBIENT, SKYLIGHT, DIRECT = 0.50, 0.12, 0.62


def surface_normals(kind: np.ndarray, geom: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Unit outward normals (n, 3) at points p (n, 3) on primitives of the given kinds and geometry."""
    n = np.empty_like(p)
    box = kind == BOX
    if box.any():
        g, q = geom[box], p[box]
        dist = np.concatenate([np.abs(q - g[:, :3]), np.abs(q - g[:, 3:])], axis=1)
        face = dist.argmin(axis=1)
        nb = np.zeros_like(q)
        nb[np.arange(len(q)), face % 3] = np.where(face < 3, -1.0, 1.0)
        n[box] = nb
    cyl = kind == CYLINDER
    if cyl.any():
        g, q = geom[cyl], p[cyl]
        nc = np.stack([q[:, 0] - g[:, 0], q[:, 1] - g[:, 1], np.zeros(len(q))], 1) / g[:, 3:4]
        nc[q[:, 2] >= g[:, 5] - 1e-3] = (0.0, 0.0, 1.0)
        n[cyl] = nc
    ell = ~(box | cyl)
    if ell.any():
        g, q = geom[ell], p[ell]
        ne = (q - g[:, :3]) / (g[:, 3:] ** 2)
        n[ell] = ne / np.linalg.norm(ne, axis=1, keepdims=True)
    return n


def fence_solid(p: np.ndarray, par: np.ndarray, top: float) -> np.ndarray:
    """Which hit points on a fence are slats or rails (the rest is see-through)."""
    pitch, fill, axis, mesh = (float(v) for v in par)
    u = p[:, 1] if axis > 0.5 else p[:, 0]
    z = p[:, 2]
    if mesh > 0.5:  # wire mesh with posts every 2.5 m
        cells = (np.mod(u / pitch, 1.0) < 0.5) | (np.mod(z / pitch, 1.0) < 0.5)
        return cells | (np.mod(u / 2.5, 1.0) < 0.04) | (z > top - 0.06)
    slats = np.mod(u / pitch, 1.0) < fill
    rails = (np.abs(z - 0.3) < 0.05) | (z > top - 0.08) | (np.abs(z - top * 0.75) < 0.05)
    return slats | rails


def _frac(v: np.ndarray) -> np.ndarray:
    return v - np.floor(v)


def albedo(prims: Primitives, obj: np.ndarray, p: np.ndarray, n: np.ndarray,
           noise: np.ndarray, fine: np.ndarray) -> np.ndarray:
    """Unlit colours (m, 3) of points p on primitives `obj` (indices into prims) with normals n."""
    tex = prims.tex[obj]
    col = prims.col[obj].copy()
    top = n[:, 2] > 0.5
    col[top] = prims.col2[obj[top]]
    grain = sample(fine, p[:, 0] * 9.0 + p[:, 2] * 5.0, p[:, 1] * 9.0 - p[:, 2] * 5.0)
    out = col * (1.0 + 0.05 * grain)[:, None]
    _walls(out, prims, obj, p, n, tex == WALL)
    _leaves(out, p, n, tex == LEAF, noise, fine, prims.par[obj, 0])
    _car(out, prims, obj, p, n, tex)
    _roof(out, p, n, tex == ROOF)
    _bark(out, p, tex == BARK, fine)
    _brick(out, p, tex == BRICK)
    lamp = (tex == LAMP) & (n[:, 2] < -0.5)
    out[lamp] = (0.95, 0.93, 0.80)
    glass = (tex == GLASS) & (np.abs(n[:, 2]) < 0.5)
    out[glass] = out[glass] * 0.6 + 0.4 * np.asarray((0.45, 0.55, 0.60))
    fence = tex == FENCE_SLATS
    out[fence] *= (0.9 + 0.1 * np.sign(np.sin(p[fence, 0] * 40 + p[fence, 1] * 40)))[:, None]
    return out


def _walls(out: np.ndarray, prims: Primitives, obj: np.ndarray, p: np.ndarray, n: np.ndarray,
           sel: np.ndarray) -> None:
    """Window grid on walls (a shop front on the ground floor when par[3] is set)."""
    side = sel & (np.abs(n[:, 2]) < 0.5)
    if not side.any():
        return
    par = prims.par[obj[side]]
    g = prims.geom[obj[side]]
    q = p[side]
    u = np.where(np.abs(n[side, 0]) > 0.5, q[:, 1], q[:, 0])
    z = q[:, 2] - g[:, 2]
    spacing, floor_h, width = par[:, 0], par[:, 1], par[:, 2]
    fu, fz = _frac(u / spacing), _frac(z / floor_h)
    window = (np.abs(fu - 0.5) < width / 2) & (fz > 0.32) & (fz < 0.78) & (z < g[:, 5] - g[:, 2] - 0.5)
    shop = (par[:, 3] > 0.5) & (z > 0.3) & (z < 2.6) & (_frac(u / 6.0) > 0.15)
    door = (par[:, 3] < 0.5) & (np.abs(fu - 0.5) < 0.18) & (z < 2.1) & (_frac(u / (spacing * 5)) < 0.2)
    glass = np.asarray((0.16, 0.21, 0.27)) + 0.08 * _frac(q[:, 2:3] * 0.37 + u[:, None] * 0.11)
    block = out[side]
    block[window | shop] = glass[window | shop]
    block[door] = block[door] * 0.45
    out[side] = block


def _leaves(out: np.ndarray, p: np.ndarray, n: np.ndarray, sel: np.ndarray, noise: np.ndarray,
            fine: np.ndarray, seed: np.ndarray) -> None:
    if not sel.any():
        return
    q = p[sel] * 10.0
    x, y, z = q[:, 0] + seed[sel], q[:, 1], q[:, 2]
    clumps = (sample(noise, x, y) + sample(noise, y + 97.0, z) + sample(noise, z + 41.0, x)) * 0.6
    leaves = sample(fine, x * 4.0, z * 4.0 + y * 4.0)
    shade = 0.82 + 0.13 * clumps + 0.10 * leaves - 0.12 * (n[sel, 2] < -0.2)
    out[sel] *= np.clip(shade, 0.45, 1.3)[:, None]


def _car(out: np.ndarray, prims: Primitives, obj: np.ndarray, p: np.ndarray, n: np.ndarray,
         tex: np.ndarray) -> None:
    side = np.abs(n[:, 2]) < 0.5
    body = (tex == CAR_BODY) & side
    if body.any():
        z = p[body, 2] - prims.geom[obj[body], 2]
        block = out[body]
        block[z < 0.32] = (0.05, 0.05, 0.06)  # tyres and sills
        lights = (z > 0.45) & (z < 0.62)
        block[lights] = block[lights] * 0.7 + 0.3
        out[body] = block
    cabin = (tex == CAR_CABIN) & side
    if cabin.any():
        g = prims.geom[obj[cabin]]
        z = (p[cabin, 2] - g[:, 2]) / (g[:, 5] - g[:, 2])
        glass = z < 0.88
        block = out[cabin]
        block[glass] = CAR_GLASS + 0.1 * z[glass, None]
        out[cabin] = block
    cabin_top = (tex == CAR_CABIN) & ~side
    if cabin_top.any():
        g = prims.geom[obj[cabin_top]]
        along_x = (g[:, 3] - g[:, 0]) >= (g[:, 4] - g[:, 1])
        t = np.where(along_x, (p[cabin_top, 0] - g[:, 0]) / (g[:, 3] - g[:, 0]),
                     (p[cabin_top, 1] - g[:, 1]) / (g[:, 4] - g[:, 1]))
        # the sloped windscreen and rear window, seen from above: glass bands at both ends of the roof,
        # so a car from a drone shows the same glass-over-paint cues as from the side at 1 m
        glass = (t < 0.24) | (t > 0.80)
        block = out[cabin_top] * 0.92
        block[glass] = CAR_GLASS + 0.08 * np.abs(t[glass, None] - 0.5)
        out[cabin_top] = block


def _roof(out: np.ndarray, p: np.ndarray, n: np.ndarray, sel: np.ndarray) -> None:
    if not sel.any():
        return
    q = p[sel]
    rows = _frac(q[:, 0] * 2.5 + q[:, 1] * 2.5 + q[:, 2] * 4.0) < 0.18
    out[sel] *= np.where(rows, 0.82, 1.0)[:, None]


def _bark(out: np.ndarray, p: np.ndarray, sel: np.ndarray, fine: np.ndarray) -> None:
    if sel.any():
        q = p[sel]
        out[sel] *= (0.85 + 0.15 * sample(fine, q[:, 2] * 6, (q[:, 0] + q[:, 1]) * 60))[:, None]


def _brick(out: np.ndarray, p: np.ndarray, sel: np.ndarray) -> None:
    if sel.any():
        mortar = _frac(p[sel, 2] / 0.25) < 0.15
        out[sel] *= np.where(mortar, 0.8, 1.0)[:, None]


def sunlight(n: np.ndarray, sun: np.ndarray) -> np.ndarray:
    """Lambert light (n,) for normals n: ambient, sky light from above, direct sun."""
    return AMBIENT + SKYLIGHT * n[:, 2] + DIRECT * np.maximum(n @ sun, 0.0)


def sky(d: np.ndarray, zenith: np.ndarray, horizon: np.ndarray, sun: np.ndarray,
        clouds: np.ndarray) -> np.ndarray:
    """Sky colours (n, 3) for view directions d (n, 3): gradient, sun glow and clouds."""
    up = np.clip(d[:, 2], 0.0, 1.0)
    mix = np.clip(up / 0.55, 0.0, 1.0) ** 0.7
    col = horizon[None, :] * (1 - mix[:, None]) + zenith[None, :] * mix[:, None]
    glow = np.clip(d @ sun, 0.0, 1.0) ** 24
    col = col + 0.35 * glow[:, None]
    z = np.maximum(d[:, 2], 0.04)
    cloud = sample(clouds, d[:, 0] / z * 22.0, d[:, 1] / z * 22.0)
    cover = np.clip((cloud - 0.35) * 0.9, 0.0, 0.85) * np.clip(up / 0.08, 0.0, 1.0)
    col = col * (1 - cover[:, None]) + np.asarray((0.93, 0.94, 0.96)) * cover[:, None]
    return np.clip(col, 0.0, 1.0)
