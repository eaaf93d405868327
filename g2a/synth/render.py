"""Vectorised ray casting of one frame: nearest hit among the ground plane and the nearby primitives.

Per frame: cull the primitives near the camera to those whose projected bounds meet the image, intersect
each with the rays of its screen rectangle only (front to back, depth test), then shade every visible
point at once: primitives, ground (class raster), sky; add haze with distance and mild sensor noise.
"""

from __future__ import annotations

import numpy as np

from g2a.synth import shading
from g2a.synth.camera import Camera, Pose
from g2a.synth.classes import SKY
from g2a.synth.geometry import BOX, CYLINDER, EPS, FENCE_SLATS, Primitives, safe_inverse, slab
from g2a.synth.noise import sample
from g2a.synth.world import World

# Primitives farther than this are not drawn: the ground or sky behind them shows. The haze does not hide
# them (its 1 - 1/e distance is 120 to 170 m: 41 to 53 % at 90 m); the data's default keeps it (README, "Data";
# benchmarks/view_distance.py measures what it changes).
VIEW_DISTANCE = 90.0
NEAR = 0.05
UNSET = 255

# Corners of a box by bit pattern and the 12 edges joining corners that differ in one bit.
_CORNER_BITS = np.array([[(c >> a) & 1 for a in range(3)] for c in range(8)], np.float64)
_EDGES = np.array([(c, c | (1 << a)) for c in range(8) for a in range(3) if not c & (1 << a)])
_CORNER_BITS.flags.writeable = False
_EDGES.flags.writeable = False


class Rays:
    """A frame's ray directions and the per-ray terms that intersections reuse."""

    def __init__(self, d: np.ndarray, inv: np.ndarray) -> None:
        self.d = d
        self.inv = inv
        self.dd = d * d
        self.a_xy = self.dd[..., 0] + self.dd[..., 1] + 1e-12
        self.dxy = np.ascontiguousarray(d[..., :2])
        self.inv_axes = tuple(np.ascontiguousarray(inv[..., a]) for a in range(3))

    def box(self, o: np.ndarray, g: np.ndarray, rect: tuple[slice, slice]) -> np.ndarray:
        return slab((o[0], o[1], o[2]), tuple(v[rect] for v in self.inv_axes), g)

    def ellipsoid(self, o: np.ndarray, g: np.ndarray, rect: tuple[slice, slice]) -> np.ndarray:
        inv_r = 1.0 / g[3:]
        oc = (o - g[:3]) * inv_r
        c = float(oc @ oc) - 1.0
        if c <= 0:  # the camera is inside: draw nothing
            return np.full(self.a_xy[rect].shape, np.inf)
        a = self.dd[rect] @ (inv_r * inv_r)
        b = self.d[rect] @ (oc * inv_r)
        disc = b * b - a * c
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
        return np.where((disc >= 0) & (t > EPS), t, np.inf)

    def cylinder(self, o: np.ndarray, g: np.ndarray, rect: tuple[slice, slice]) -> np.ndarray:
        cx, cy, z0, r, _, z1 = g
        ox, oy = o[0] - cx, o[1] - cy
        a = self.a_xy[rect]
        b = self.dxy[rect] @ np.array([ox, oy])
        c = ox * ox + oy * oy - r * r
        disc = b * b - a * c
        t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
        z = o[2] + t * self.d[rect][..., 2]
        side = np.where((disc >= 0) & (t > EPS) & (z >= z0) & (z <= z1), t, np.inf)
        if o[2] <= z1:  # the top cap is visible only from above
            return side
        tc = (z1 - o[2]) * self.inv[rect][..., 2]
        px = ox + tc * self.d[rect][..., 0]
        py = oy + tc * self.d[rect][..., 1]
        return np.minimum(side, np.where((tc > EPS) & (px * px + py * py <= r * r), tc, np.inf))


class Renderer:
    """Renders frames of one world at one resolution."""

    def __init__(self, world: World, height: int, width: int, view_distance: float = VIEW_DISTANCE) -> None:
        self.world = world
        self.view_distance = view_distance
        self.camera = Camera(height, width)
        p = world.params
        self.sun = np.asarray(p.sun)
        self.zenith = np.asarray(p.sky_zenith)
        self.horizon = np.asarray(p.sky_horizon)

    def render(self, pose: Pose, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """RGB (H, W, 3) uint8 and class ids (H, W) uint8 of the view from `pose`."""
        cam = self.camera
        h, w = cam.height, cam.width
        o = np.array([pose.x, pose.y, pose.z])
        d = cam.rays(pose.yaw)
        inv = safe_inverse(d)
        down = d[..., 2] < -1e-6
        depth = np.where(down, pose.z / np.where(down, -d[..., 2], 1.0), np.inf)
        owner = np.full((h, w), -1, np.int32)
        rays = Rays(d, inv)
        prims, order, rects, dist = self._candidates(o, pose.yaw)
        for k, (r0, r1, c0, c1), nearest in zip(order.tolist(), rects.tolist(), dist.tolist(), strict=True):
            block = depth[r0:r1, c0:c1]
            if nearest >= block.max():  # hidden behind what is already drawn in its rectangle
                continue
            self._draw(prims, k, o, rays, (slice(r0, r1), slice(c0, c1)), block, owner[r0:r1, c0:c1])
        rgb = np.empty((h, w, 3), np.float32)
        label = np.full((h, w), UNSET, np.uint8)
        self._shade_objects(prims, owner, o, d, depth, rgb, label)
        self._shade_ground(owner, o, d, depth, rgb, label)
        sky = ~np.isfinite(depth)
        rgb[sky] = shading.sky(d[sky], self.zenith, self.horizon, self.sun, self.world.noise)
        label[sky] = SKY
        self._haze(rgb, depth)
        rgb += rng.normal(0.0, 0.012, rgb.shape).astype(np.float32)
        image = np.clip(rgb * 255.0 + 0.5, 0, 255).astype(np.uint8)
        return image, label

    # --- visibility -----------------------------------------------------------------------------------
    def _candidates(self, o: np.ndarray, yaw: float) -> tuple[Primitives, np.ndarray, np.ndarray, np.ndarray]:
        """Primitives near the camera, the indices of those in view (front to back) and their rectangles."""
        prims, lo, hi = self.world.prims_between(o[0] - 3.0, o[0] + self.view_distance)
        if len(prims) == 0:
            return prims, np.zeros(0, np.int64), np.zeros((0, 4), np.int64), np.zeros(0)
        gap = np.maximum(np.maximum(lo - o, o - hi), 0.0)
        dist = np.sqrt((gap * gap).sum(axis=1))
        near = np.nonzero(dist < self.view_distance)[0]
        rects, ok = self._screen_rects(o, yaw, lo[near], hi[near])
        keep = near[ok]
        rects = rects[ok]
        sort = np.argsort(dist[keep], kind="stable")
        return prims, keep[sort], rects[sort], dist[keep][sort]

    def _screen_rects(self, o: np.ndarray, yaw: float, lo: np.ndarray, hi: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray]:
        """Conservative pixel rectangles (r0, r1, c0, c1) of boxes, clipped at the near plane."""
        cam = self.camera
        fwd, right, up = cam.basis(yaw)
        corners = lo[:, None, :] + (hi - lo)[:, None, :] * _CORNER_BITS[None]  # (M, 8, 3)
        rel = corners - o
        z = rel @ fwd
        a, b = _EDGES[:, 0], _EDGES[:, 1]
        za, zb = z[:, a], z[:, b]
        cross = (za - NEAR) * (zb - NEAR) < 0
        s = np.where(cross, (NEAR - za) / np.where(cross, zb - za, 1.0), 0.0)
        clipped = rel[:, a] + (rel[:, b] - rel[:, a]) * s[..., None]
        pts = np.concatenate([rel, clipped], axis=1)  # (M, 20, 3)
        valid = np.concatenate([z >= NEAR, cross], axis=1)
        pz = np.maximum(pts @ fwd, NEAR)
        u = cam.width / 2 + cam.focal * (pts @ right) / pz
        v = cam.height / 2 - cam.focal * (pts @ up) / pz
        inf = np.inf
        u0 = np.where(valid, u, inf).min(axis=1)
        u1 = np.where(valid, u, -inf).max(axis=1)
        v0 = np.where(valid, v, inf).min(axis=1)
        v1 = np.where(valid, v, -inf).max(axis=1)
        ok = valid.any(axis=1)
        with np.errstate(invalid="ignore"):
            c0 = np.clip(np.floor(u0 - 0.5), 0, cam.width)
            c1 = np.clip(np.floor(u1 - 0.5) + 2, 0, cam.width)
            r0 = np.clip(np.floor(v0 - 0.5), 0, cam.height)
            r1 = np.clip(np.floor(v1 - 0.5) + 2, 0, cam.height)
        ok &= (c1 > c0) & (r1 > r0)
        rects = np.stack([r0, r1, c0, c1], axis=1)
        rects = np.where(ok[:, None], rects, 0).astype(np.int64)
        return rects, ok

    @staticmethod
    def _draw(prims: Primitives, k: int, o: np.ndarray, rays: Rays, rect: tuple[slice, slice], depth: np.ndarray,
              owner: np.ndarray) -> None:
        """Depth-test one primitive against the rays of its rectangle (views into the frame buffers)."""
        kind = int(prims.kind[k])
        g = prims.geom[k]
        if kind == BOX:
            t = rays.box(o, g, rect)
        elif kind == CYLINDER:
            t = rays.cylinder(o, g, rect)
        else:
            t = rays.ellipsoid(o, g, rect)
        win = t < depth
        if kind == BOX and prims.tex[k] == FENCE_SLATS and win.any():
            d = rays.d[rect]
            idx = np.nonzero(win)
            p = o + t[idx][:, None] * d[idx]
            solid = shading.fence_solid(p, prims.par[k], float(prims.geom[k, 5]))
            win[idx[0][~solid], idx[1][~solid]] = False
        if win.any():
            depth[win] = t[win]
            owner[win] = k

    # --- shading --------------------------------------------------------------------------------------
    def _shade_objects(self, prims: Primitives, owner: np.ndarray, o: np.ndarray, d: np.ndarray, depth: np.ndarray,
                       rgb: np.ndarray, label: np.ndarray) -> None:
        sel = owner >= 0
        if not sel.any():
            return
        obj = owner[sel]
        p = o + depth[sel][:, None] * d[sel]
        n = shading.surface_normals(prims.kind[obj], prims.geom[obj], p)
        colour = shading.albedo(prims, obj, p, n, self.world.noise, self.world.fine_noise)
        rgb[sel] = colour * shading.sunlight(n, self.sun)[:, None]
        label[sel] = prims.cls[obj]

    def _shade_ground(self, owner: np.ndarray, o: np.ndarray, d: np.ndarray, depth: np.ndarray,
                      rgb: np.ndarray, label: np.ndarray) -> None:
        sel = (owner < 0) & np.isfinite(depth)
        t = depth[sel]
        x = o[0] + t * d[sel][:, 0]
        y = o[1] + t * d[sel][:, 1]
        cls, colour = self.world.ground(x, y, t)
        world = self.world
        grain = 1.0 + 0.07 * sample(world.noise, x * 3.0, y * 3.0) + 0.05 * sample(world.fine_noise, x * 25.0,
                                                                                     y * 25.0)
        rgb[sel] = colour * grain[:, None]
        label[sel] = cls

    def _haze(self, rgb: np.ndarray, depth: np.ndarray) -> None:
        finite = np.isfinite(depth)
        f = np.zeros(depth.shape, np.float32)
        f[finite] = 1.0 - np.exp(-depth[finite] / self.world.params.fog_distance)
        rgb += (self.horizon[None, None, :].astype(np.float32) - rgb) * f[..., None]
