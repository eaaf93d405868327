"""Primitives of the street (axis-aligned boxes, vertical cylinders, axis-aligned ellipsoids) and
vectorised ray intersections. Every intersection broadcasts: one origin and many directions (camera
rays) or many origins and one direction (shadow rays toward the sun). Misses are +inf."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

BOX, CYLINDER, ELLIPSOID = 0, 1, 2
EPS = 1e-4

# Texture kinds (how `shading.py` colours a hit).
PLAIN, WALL, LEAF, CAR_BODY, CAR_CABIN, FENCE_SLATS, ROOF, BARK, BRICK, LAMP, GLASS = range(11)


@dataclass
class Primitives:
    """A table of primitives. geom per kind: box (x0, y0, z0, x1, y1, z1); cylinder (cx, cy, z0, r, -, z1);
    ellipsoid (cx, cy, cz, rx, ry, rz). col: main colour, col2: top/secondary colour (RGB in 0..1);
    par: four texture parameters."""

    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    geom: np.ndarray = field(default_factory=lambda: np.zeros((0, 6)))
    cls: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint8))
    tex: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int8))
    col: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    col2: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    par: np.ndarray = field(default_factory=lambda: np.zeros((0, 4), np.float32))

    def __len__(self) -> int:
        return len(self.kind)

    @staticmethod
    def concat(parts: list[Primitives]) -> Primitives:
        """One table holding the rows of every part, in order."""
        if not parts:
            return Primitives()
        names = ("kind", "geom", "cls", "tex", "col", "col2", "par")
        return Primitives(**{n: np.concatenate([getattr(p, n) for p in parts]) for n in names})

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned bounding boxes (lo (N, 3), hi (N, 3))."""
        g = self.geom
        lo, hi = g[:, :3].copy(), g[:, 3:].copy()
        cyl = self.kind == CYLINDER
        r = g[cyl, 3]
        lo[cyl] = np.stack([g[cyl, 0] - r, g[cyl, 1] - r, g[cyl, 2]], 1)
        hi[cyl] = np.stack([g[cyl, 0] + r, g[cyl, 1] + r, g[cyl, 5]], 1)
        ell = self.kind == ELLIPSOID
        lo[ell] = g[ell, :3] - g[ell, 3:]
        hi[ell] = g[ell, :3] + g[ell, 3:]
        return lo, hi

    def contains(self, point: tuple[float, float, float]) -> np.ndarray:
        """Which primitives hold `point` (N bools): a camera there would see the inside of an object."""
        g, p = self.geom, np.asarray(point, np.float64)
        lo, hi = self.bounds()
        inside = np.all((lo <= p) & (p <= hi), axis=1)  # exact for boxes, a prefilter for the rest
        cyl, ell = self.kind == CYLINDER, self.kind == ELLIPSOID
        inside[cyl] &= ((p[:2] - g[cyl, :2]) ** 2).sum(1) <= g[cyl, 3] ** 2
        inside[ell] &= (((p - g[ell, :3]) / g[ell, 3:]) ** 2).sum(1) <= 1.0
        return inside


class PrimitiveList:
    """Collects primitives one at a time, then freezes them into a `Primitives` table."""

    def __init__(self) -> None:
        self._rows: list[tuple[int, tuple[float, ...], int, int, tuple, tuple, tuple]] = []

    def _add(self, kind: int, geom: tuple[float, ...], cls: int, col: tuple, col2: tuple | None,
             tex: int, par: tuple) -> None:
        par4 = tuple(par) + (0.0,) * (4 - len(par))
        self._rows.append((kind, geom, cls, tex, tuple(col), tuple(col if col2 is None else col2), par4))

    def box(self, lo: tuple[float, float, float], hi: tuple[float, float, float], cls: int, col: tuple,
            col2: tuple | None = None, tex: int = PLAIN, par: tuple = ()) -> None:
        x0, x1 = sorted((lo[0], hi[0]))
        y0, y1 = sorted((lo[1], hi[1]))
        z0, z1 = sorted((lo[2], hi[2]))
        self._add(BOX, (x0, y0, z0, x1, y1, z1), cls, col, col2, tex, par)

    def cylinder(self, cx: float, cy: float, r: float, z0: float, z1: float, cls: int, col: tuple,
                 col2: tuple | None = None, tex: int = PLAIN, par: tuple = ()) -> None:
        self._add(CYLINDER, (cx, cy, z0, r, 0.0, z1), cls, col, col2, tex, par)

    def ellipsoid(self, c: tuple[float, float, float], r: tuple[float, float, float], cls: int, col: tuple,
                  col2: tuple | None = None, tex: int = PLAIN, par: tuple = ()) -> None:
        self._add(ELLIPSOID, (*c, *r), cls, col, col2, tex, par)

    def freeze(self) -> Primitives:
        if not self._rows:
            return Primitives()
        kind, geom, cls, tex, col, col2, par = zip(*self._rows, strict=True)
        return Primitives(
            kind=np.array(kind, np.int8), geom=np.array(geom, np.float64), cls=np.array(cls, np.uint8),
            tex=np.array(tex, np.int8), col=np.clip(np.array(col, np.float32), 0, 1),
            col2=np.clip(np.array(col2, np.float32), 0, 1), par=np.array(par, np.float32),
        )


def safe_inverse(d: np.ndarray) -> np.ndarray:
    """1/d with components bounded away from zero (no inf * 0 in the slab test)."""
    d = np.where(np.abs(d) < 1e-9, 1e-9, d)
    return 1.0 / d


def hit_box(o: np.ndarray, inv: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Distance along each ray to box g (slab test); a ray starting inside misses."""
    return slab(tuple(o[..., a] for a in range(3)), tuple(inv[..., a] for a in range(3)), g)


def slab(o: tuple, inv: tuple, g: np.ndarray) -> np.ndarray:
    """The slab test on per-axis components (each a scalar or an array): one pass per axis, no reduction
    over a short trailing axis (which numpy does slowly)."""
    near = far = None
    for a in range(3):
        t0 = (g[a] - o[a]) * inv[a]
        t1 = (g[a + 3] - o[a]) * inv[a]
        lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
        near = lo if near is None else np.maximum(near, lo)
        far = hi if far is None else np.minimum(far, hi)
    return np.where((near <= far) & (near > EPS), near, np.inf)


def hit_cylinder(o: np.ndarray, d: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Distance to a vertical cylinder with a top cap (the bottom stands on the ground or is unseen)."""
    cx, cy, z0, r, _, z1 = g
    ox, oy, oz = o[..., 0] - cx, o[..., 1] - cy, o[..., 2]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    a = dx * dx + dy * dy + 1e-12
    b = ox * dx + oy * dy
    c = ox * ox + oy * oy - r * r
    disc = b * b - a * c
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    z = oz + t * dz
    side = np.where((disc >= 0) & (t > EPS) & (z >= z0) & (z <= z1), t, np.inf)
    dz_safe = np.where(np.abs(dz) < 1e-9, 1e-9, dz)
    tc = (z1 - oz) / dz_safe
    px, py = ox + tc * dx, oy + tc * dy
    cap = np.where((tc > EPS) & (px * px + py * py <= r * r), tc, np.inf)
    return np.minimum(side, cap)


def hit_ellipsoid(o: np.ndarray, d: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Distance to an axis-aligned ellipsoid (entry point; a ray starting inside misses)."""
    inv_r = 1.0 / g[3:]
    oc = (o - g[:3]) * inv_r
    dd = d * inv_r
    a = (dd * dd).sum(axis=-1)
    b = (oc * dd).sum(axis=-1)
    c = (oc * oc).sum(axis=-1) - 1.0
    disc = b * b - a * c
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    return np.where((disc >= 0) & (t > EPS) & (c > 0), t, np.inf)


def hit(kind: int, o: np.ndarray, d: np.ndarray, inv: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Distance along rays (o, d) to one primitive of `kind` with geometry g (inv = 1 / d)."""
    if kind == BOX:
        return hit_box(o, inv, g)
    if kind == CYLINDER:
        return hit_cylinder(o, d, g)
    return hit_ellipsoid(o, d, g)

