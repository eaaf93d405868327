"""A world: street parameters, noise textures and lazily generated, cached tiles.

Everything is a function of (seed, world id): tile k of a world is the same whatever other tiles were
generated and in which order, so the world does not depend on how many frames are rendered.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from g2a.synth import palette as pal
from g2a.synth.classes import GROUND, PLANT, ROAD
from g2a.synth.geometry import Primitives, hit, safe_inverse
from g2a.synth.layout import TileBuilder, TileContent
from g2a.synth.noise import value_noise
from g2a.synth.street import HALF_Y, NX, NY, RES, TILE, StreetParams

SHADOW_STEP = 2  # ground shadows are traced every SHADOW_STEP raster cells (0.2 m)
GROUND_AMBIENT, GROUND_DIRECT = 0.58, 0.62  # ground light: ambient + direct * sun elevation (unless shaded)
LIT_SCALE = 200.0  # lit ground colours are stored as uint8 of colour * LIT_SCALE (headroom above 1)
FAR_GROUND = 400.0  # ground hits farther than this use the street's cross-section profile


@dataclass
class Tile:
    """A tile ready to render: its primitives (with bounds) and its ground raster including shadows."""

    index: int
    prims: Primitives
    lo: np.ndarray
    hi: np.ndarray
    cls: np.ndarray  # (NX, NY) uint8
    rgb: np.ndarray  # (NX, NY, 3) uint8, lit colour (sun and shadows applied) times LIT_SCALE


class World:
    """One synthetic street, generated on demand tile by tile."""

    def __init__(self, seed: int, world_id: int, cache_tiles: int = 12) -> None:
        self.seed = seed
        self.world_id = world_id
        self.params = StreetParams.draw(self._rng("params"))
        tex_rng = self._rng("textures")
        self.noise = value_noise(tex_rng)
        self.fine_noise = value_noise(tex_rng, cells=(32, 64, 128, 256))
        self._contents: OrderedDict[int, TileContent] = OrderedDict()
        self._tiles: OrderedDict[int, Tile] = OrderedDict()
        self._cache = cache_tiles
        self._near: dict[tuple[int, int], tuple[Primitives, np.ndarray, np.ndarray]] = {}
        self._full_light = GROUND_AMBIENT + GROUND_DIRECT * self.params.sun[2]

    def _rng(self, what: str, index: int = 0) -> np.random.Generator:
        code = {"params": 0, "textures": 1, "tile": 2}[what]
        return np.random.default_rng([self.seed, self.world_id, code, index + (1 << 20)])

    # --- tiles ----------------------------------------------------------------------------------------
    def content(self, index: int) -> TileContent:
        """Primitives and unlit ground raster of tile `index` (cached)."""
        if index not in self._contents:
            self._contents[index] = TileBuilder(self.params, index, self._rng("tile", index)).build()
            while len(self._contents) > self._cache + 3:
                self._contents.popitem(last=False)
        self._contents.move_to_end(index)
        return self._contents[index]

    def tile(self, index: int) -> Tile:
        """Tile `index`, lit, with the shadows that its own and its neighbours' objects cast (cached)."""
        if index not in self._tiles:
            own = self.content(index)
            prims = own.prims
            lo, hi = prims.bounds()
            casters = Primitives.concat([self.content(k).prims for k in (index - 1, index, index + 1)])
            lit = self._light_ground(index, own, casters)
            self._tiles[index] = Tile(index, prims, lo, hi, own.cls, lit)
            while len(self._tiles) > self._cache:
                self._tiles.popitem(last=False)
                self._near.clear()
        self._tiles.move_to_end(index)
        return self._tiles[index]

    def _light_ground(self, index: int, content: TileContent, casters: Primitives) -> np.ndarray:
        """Ground colours times sunlight, darkened where a primitive blocks the sun."""
        shadow = self._shadow_mask(index * TILE, casters)
        sun = np.asarray(self.params.sun)
        light = (GROUND_AMBIENT + GROUND_DIRECT * sun[2] * (1.0 - shadow)).astype(np.float32)
        lit = content.rgb.astype(np.float32) * (light[..., None] * (LIT_SCALE / 255.0))
        return np.clip(lit + 0.5, 0, 255).astype(np.uint8)

    def _shadow_mask(self, x0: float, casters: Primitives) -> np.ndarray:
        """1 where the sun is blocked, on the tile's raster (traced on a coarser grid, then repeated)."""
        nx, ny = NX // SHADOW_STEP, NY // SHADOW_STEP
        step = RES * SHADOW_STEP
        mask = np.zeros((nx, ny), np.float32)
        sun = np.asarray(self.params.sun)
        inv = safe_inverse(sun)
        reach = sun[:2] / sun[2]  # shadow offset per metre of height
        lo, hi = casters.bounds()
        for k in range(len(casters)):
            top = hi[k, 2]
            sx = sorted((lo[k, 0], hi[k, 0], lo[k, 0] - reach[0] * top, hi[k, 0] - reach[0] * top))
            sy = sorted((lo[k, 1], hi[k, 1], lo[k, 1] - reach[1] * top, hi[k, 1] - reach[1] * top))
            i0, i1 = (int(np.clip(np.floor((v - x0) / step), 0, nx)) for v in (sx[0], sx[-1] + step))
            j0, j1 = (int(np.clip(np.floor((v + HALF_Y) / step), 0, ny)) for v in (sy[0], sy[-1] + step))
            if i1 <= i0 or j1 <= j0:
                continue
            gx = x0 + (np.arange(i0, i1) + 0.5) * step
            gy = -HALF_Y + (np.arange(j0, j1) + 0.5) * step
            origins = np.zeros((i1 - i0, j1 - j0, 3))
            origins[..., 0] = gx[:, None]
            origins[..., 1] = gy[None, :]
            t = hit(int(casters.kind[k]), origins, sun, inv, casters.geom[k])
            mask[i0:i1, j0:j1] = np.maximum(mask[i0:i1, j0:j1], np.isfinite(t))
        return np.repeat(np.repeat(mask, SHADOW_STEP, 0), SHADOW_STEP, 1)

    # --- queries used by the renderer -----------------------------------------------------------------
    def prims_between(self, x_min: float, x_max: float) -> tuple[Primitives, np.ndarray, np.ndarray]:
        """Primitives (and their bounds) of every tile that overlaps [x_min, x_max]."""
        k0, k1 = int(np.floor(x_min / TILE)), int(np.floor(x_max / TILE))
        key = (k0, k1)
        if key not in self._near:
            tiles = [self.tile(k) for k in range(k0, k1 + 1)]
            self._near.clear()
            self._near[key] = (
                Primitives.concat([t.prims for t in tiles]),
                np.concatenate([t.lo for t in tiles]), np.concatenate([t.hi for t in tiles]),
            )
        return self._near[key]

    def ground(self, x: np.ndarray, y: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Class ids and lit colours (n, 3) of ground points."""
        cls = np.full(x.shape, PLANT, np.uint8)
        rgb = np.empty(x.shape + (3,), np.float32)
        rgb[:] = np.asarray(pal.MEADOW, np.float32) * self._full_light
        near = (np.abs(y) < HALF_Y) & (dist < FAR_GROUND)
        far = (np.abs(y) < HALF_Y) & ~near
        self._far_profile(y[far], cls, rgb, far)
        tile_index = np.floor(x / TILE).astype(np.int64)
        if not near.any():
            return cls, rgb
        k_near = tile_index[near]
        flat = (np.clip(((x[near] - k_near * TILE) / RES).astype(np.int64), 0, NX - 1) * NY
                + np.clip(((y[near] + HALF_Y) / RES).astype(np.int64), 0, NY - 1))
        k_min, k_max = int(k_near.min()), int(k_near.max())
        if k_min == k_max:
            tile = self.tile(k_min)
            cls[near] = tile.cls.reshape(-1)[flat]
            rgb[near] = tile.rgb.reshape(-1, 3)[flat] * (1.0 / LIT_SCALE)
            return cls, rgb
        near_idx = np.nonzero(near)[0]
        for k in range(k_min, k_max + 1):
            part = k_near == k
            if part.any():
                tile = self.tile(k)
                cls[near_idx[part]] = tile.cls.reshape(-1)[flat[part]]
                rgb[near_idx[part]] = tile.rgb.reshape(-1, 3)[flat[part]] * (1.0 / LIT_SCALE)
        return cls, rgb

    def _far_profile(self, y: np.ndarray, cls: np.ndarray, rgb: np.ndarray, where: np.ndarray) -> None:
        """Very distant ground: road, then sidewalk, then lawn, by distance from the centre line."""
        p = self.params
        q = np.abs(y)
        far_cls = np.where(q < p.road_half, ROAD, np.where(q < p.road_half + 4.0, GROUND, PLANT)).astype(np.uint8)
        table = np.asarray([pal.LAWN, (0, 0, 0), p.asphalt, (0, 0, 0), (0, 0, 0), pal.CONCRETE], np.float32)
        cls[where] = far_cls
        rgb[where] = table[far_cls] * self._full_light

