"""One tile of street: what stands where (primitives) and what covers the ground (class/colour raster).

A tile spans x in [index * TILE, (index + 1) * TILE). Its content depends only on the world's parameters
and its own random stream, so a world is the same whatever stretch of it a sequence renders.
Sides: s = -1 (right, y < 0, side index 0) and s = +1 (left, side index 1); q = |y| is the distance from
the road's centre line.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2a.synth import palette as pal
from g2a.synth.camera import route_band
from g2a.synth.classes import BUILDING, CAR, FENCE, GROUND, OTHERS, PLANT, POLE, ROAD
from g2a.synth.geometry import (
    BARK,
    BRICK,
    CAR_BODY,
    CAR_CABIN,
    FENCE_SLATS,
    GLASS,
    LAMP,
    LEAF,
    PLAIN,
    ROOF,
    WALL,
    PrimitiveList,
    Primitives,
)
from g2a.synth.street import HALF_Y, NX, NY, RES, TILE, StreetParams

SIDES = (-1, 1)
CROWN_CLEARANCE = 0.8  # metres between a street tree's crown and the route's lateral band
CROWN_STRETCH = (0.85, 1.15)  # a crown's y radius over its x radius


@dataclass
class TileContent:
    """Primitives of a tile and its ground raster (class ids and colours)."""

    index: int
    prims: Primitives
    cls: np.ndarray  # (NX, NY) uint8
    rgb: np.ndarray  # (NX, NY, 3) uint8


class Painter:
    """Paints classes and colours onto a tile's ground raster, in world coordinates."""

    def __init__(self, x0: float) -> None:
        self.x0 = x0
        self.cls = np.full((NX, NY), PLANT, np.uint8)
        self.rgb = np.empty((NX, NY, 3), np.uint8)
        self.rgb[:] = np.asarray(pal.MEADOW) * 255

    def _span(self, xa: float, xb: float, ya: float, yb: float) -> tuple[slice, slice]:
        i0, i1 = (min(max(round((v - self.x0) / RES), 0), NX) for v in sorted((xa, xb)))
        j0, j1 = (min(max(round((v + HALF_Y) / RES), 0), NY) for v in sorted((ya, yb)))
        return slice(i0, i1), slice(j0, j1)

    def rect(self, xa: float, xb: float, ya: float, yb: float, cls: int, col: pal.Colour) -> None:
        si, sj = self._span(xa, xb, ya, yb)
        self.cls[si, sj] = cls
        self.rgb[si, sj] = np.asarray(col) * 255

    def side_rect(self, xa: float, xb: float, s: int, qa: float, qb: float, cls: int, col: pal.Colour) -> None:
        self.rect(xa, xb, s * qa, s * qb, cls, col)

    def ellipse(self, cx: float, cy: float, rx: float, ry: float, cls: int, col: pal.Colour) -> None:
        si, sj = self._span(cx - rx, cx + rx, cy - ry, cy + ry)
        if si.stop <= si.start or sj.stop <= sj.start:
            return
        x = self.x0 + (np.arange(si.start, si.stop) + 0.5) * RES
        y = -HALF_Y + (np.arange(sj.start, sj.stop) + 0.5) * RES
        inside = ((x[:, None] - cx) / rx) ** 2 + ((y[None, :] - cy) / ry) ** 2 <= 1.0
        self.cls[si, sj][inside] = cls
        self.rgb[si, sj][inside] = np.asarray(col) * 255


class TileBuilder:
    """Generates the content of one tile from its random stream."""

    def __init__(self, params: StreetParams, index: int, rng: np.random.Generator) -> None:
        self.p = params
        self.index = index
        self.x0 = index * TILE
        self.x1 = self.x0 + TILE
        self.rng = rng
        self.out = PrimitiveList()
        self.paint = Painter(self.x0)

    # --- entry point ----------------------------------------------------------------------------------
    def build(self) -> TileContent:
        crossing = self._crossing()
        self._road(crossing)
        for side_index, s in enumerate(SIDES):
            self._kerb_side(side_index, s, crossing)
            for xa, xb in self._segments(crossing, side_index):
                self._plots(xa, xb, side_index, s)
            self._street_furniture(side_index, s, crossing)
            self._parked_cars(side_index, s, crossing)
            self._backdrop(s)
        return TileContent(self.index, self.out.freeze(), self.paint.cls, self.paint.rgb)

    # --- helpers --------------------------------------------------------------------------------------
    def u(self, a: float, b: float) -> float:
        """A uniform draw from [a, b]; their midpoint where a plot is too narrow for the margins asked (b < a)."""
        if b < a:
            return (a + b) / 2
        return float(self.rng.uniform(a, b))

    def chance(self, p: float) -> bool:
        return bool(self.rng.random() < p)

    def _crossing(self) -> tuple[float, float] | None:
        """A cross street [xa, xb] in this tile, or None."""
        if not self.chance(0.35):
            return None
        width = self.u(8.0, 11.0)
        start = self.x0 + self.u(10.0, TILE - 10.0 - width)
        return start, start + width

    def _segments(self, crossing: tuple[float, float] | None, side_index: int) -> list[tuple[float, float]]:
        """Stretches of frontage (x ranges) that carry plots."""
        if crossing is None:
            return [(self.x0, self.x1)]
        sw = self.p.sidewalk[side_index]
        return [(self.x0, crossing[0] - sw), (crossing[1] + sw, self.x1)]

    # --- road, markings, kerbs ------------------------------------------------------------------------
    def _road(self, crossing: tuple[float, float] | None) -> None:
        p, paint = self.p, self.paint
        rh = p.road_half
        paint.rect(self.x0, self.x1, -rh, rh, ROAD, p.asphalt)
        for k in range(int(TILE // 9)):  # dashed centre line, 4.5 m dashes every 9 m
            xa = self.x0 + 9.0 * k
            paint.rect(xa, xa + 4.5, -0.07, 0.07, ROAD, p.marking)
        for s in SIDES:  # broken line between the lane and the parking strip, solid edge line
            for k in range(int(TILE // 6)):
                xa = self.x0 + 6.0 * k
                paint.side_rect(xa, xa + 2.0, s, rh - p.parking - 0.05, rh - p.parking + 0.05, ROAD, pal.MARKING_WHITE)
            paint.side_rect(self.x0, self.x1, s, rh - 0.25, rh - 0.15, ROAD, pal.darker(pal.MARKING_WHITE, 0.9))
        for _ in range(6):  # patches of repaired asphalt
            cx, cy = self.u(self.x0, self.x1), self.u(-rh, rh)
            col = pal.darker(p.asphalt, self.u(0.75, 1.15))
            paint.ellipse(cx, cy, self.u(0.5, 2.5), self.u(0.4, 1.5), ROAD, col)
        if crossing is not None:
            self._cross_street(*crossing)

    def _cross_street(self, xa: float, xb: float) -> None:
        p, paint = self.p, self.paint
        paint.rect(xa, xb, -HALF_Y, HALF_Y, ROAD, p.asphalt)
        mid = (xa + xb) / 2
        paint.rect(mid - 0.07, mid + 0.07, -HALF_Y, -p.road_half, ROAD, p.marking)
        paint.rect(mid - 0.07, mid + 0.07, p.road_half, HALF_Y, ROAD, p.marking)
        for k in range(int(2 * p.road_half)):  # zebra crossing before the junction
            y = -p.road_half + k + 0.25
            paint.rect(xa - 4.0, xa - 1.0, y, y + 0.5, ROAD, pal.MARKING_WHITE)
        paint.rect(xa - 0.8, xa - 0.5, -p.road_half, 0.0, ROAD, pal.MARKING_WHITE)  # stop line

    def _kerb_side(self, side_index: int, s: int, crossing: tuple[float, float] | None) -> None:
        p, paint = self.p, self.paint
        rh, v, sw = p.road_half, p.verge[side_index], p.sidewalk[side_index]
        if crossing is not None:  # sidewalks continue along the cross street
            for xa, xb in ((crossing[0] - sw, crossing[0]), (crossing[1], crossing[1] + sw)):
                paint.side_rect(xa, xb, s, rh, HALF_Y, GROUND, pal.vary(self.rng, pal.CONCRETE, 0.03))
        for xa, xb in self._segments(crossing, side_index):
            paint.side_rect(xa, xb, s, rh, rh + 0.2, GROUND, pal.darker(pal.CONCRETE, 1.08))  # kerb stones
            if v > 0:
                col = pal.vary(self.rng, pal.LAWN if p.verge_grass[side_index] else pal.GRAVEL, 0.05)
                paint.side_rect(xa, xb, s, rh + 0.2, rh + v, PLANT if p.verge_grass[side_index] else GROUND, col)
            paint.side_rect(xa, xb, s, rh + v, rh + v + sw, GROUND, pal.vary(self.rng, pal.CONCRETE, 0.03))
            for x in np.arange(np.ceil(xa / 1.5) * 1.5, xb, 1.5):  # slab joints
                paint.side_rect(x, x + 0.06, s, rh + v, rh + v + sw, GROUND, pal.darker(pal.CONCRETE, 0.8))

    # --- plots ----------------------------------------------------------------------------------------
    def _plots(self, xa: float, xb: float, side_index: int, s: int) -> None:
        """Split a frontage into plots and fill each with a house, shop, park or lot."""
        edges = [xa]
        while xb - edges[-1] > 26.0:
            edges.append(edges[-1] + self.u(11.0, 20.0))
        edges.append(xb)
        b = self.p.boundary(side_index)
        for pa, pb in zip(edges[:-1], edges[1:], strict=True):
            if pb - pa < 4.0:
                continue
            kind = self.rng.choice(4, p=[0.47, 0.20, 0.24, 0.09])
            (self._house, self._shop, self._park, self._lot)[kind](pa, pb, s, b)

    def _front_boundary(self, xa: float, xb: float, s: int, b: float, gap: tuple[float, float] | None) -> None:
        """Hedge, fence, wall or nothing along a plot's front, with an optional gap (driveway)."""
        kind = self.rng.choice(4, p=[0.50, 0.25, 0.12, 0.13])
        pieces = [(xa + 0.3, xb - 0.3)] if gap is None else [(xa + 0.3, gap[0]), (gap[1], xb - 0.3)]
        # hedges, board fences and walls up to 5-5.5 m: the camera rises over their tops at every height, so
        # fences fade out over 2-6 m instead of vanishing between 3 and 4 m
        height = {0: self.u(1.2, 5.5), 1: self.u(1.2, 5.5), 2: self.u(1.0, 5.0)}.get(int(kind), 0.0)
        colour = (pal.vary(self.rng, pal.HEDGE, 0.12) if kind == 0 else pal.pick(self.rng, pal.FENCES)
                  if kind == 1 else pal.pick(self.rng, pal.WALLS))
        style = (self.u(0.15, 0.3), self.u(0.5, 0.8), 0.0, float(self.chance(0.3)))
        for pa, pb in pieces:
            if pb - pa < 0.5:
                continue
            if kind == 0:
                depth = self.u(0.6, 1.3)
                self.out.box((pa, s * (b + 0.1), 0.0), (pb, s * (b + 0.1 + depth), height), PLANT, colour, tex=LEAF)
            elif kind == 1:
                self.fence_x(pa, pb, s * (b + 0.15), height, colour, style)
            elif kind == 2:
                self.out.box((pa, s * (b + 0.1), 0.0), (pb, s * (b + 0.4), height), BUILDING, colour,
                             pal.darker(colour, 0.8), tex=BRICK)

    def fence_x(self, xa: float, xb: float, y: float, height: float, col: pal.Colour, style: tuple) -> None:
        """A slatted fence along x (style: slat pitch, solid fraction, axis, mesh flag)."""
        self.out.box((xa, y - 0.03, 0.0), (xb, y + 0.03, height), FENCE, col, tex=FENCE_SLATS,
                     par=(style[0], style[1], 0.0, style[3]))

    def fence_y(self, x: float, ya: float, yb: float, height: float, col: pal.Colour, style: tuple) -> None:
        self.out.box((x - 0.03, ya, 0.0), (x + 0.03, yb, height), FENCE, col, tex=FENCE_SLATS,
                     par=(style[0], style[1], 1.0, style[3]))

    def _lawn(self, xa: float, xb: float, s: int, qa: float, qb: float) -> None:
        paint = self.paint
        paint.side_rect(xa, xb, s, qa, qb, PLANT, pal.vary(self.rng, pal.LAWN, 0.10))
        for _ in range(int(self.rng.integers(0, 4))):  # bare patches and flower beds
            cx, q = self.u(xa, xb), self.u(qa, qb)
            col = pal.vary(self.rng, pal.DIRT, 0.1)
            paint.ellipse(cx, s * q, self.u(0.8, 3.0), self.u(0.6, 2.5), GROUND, col)

    def _house(self, xa: float, xb: float, s: int, b: float) -> None:
        width = xb - xa
        drive_w = 3.0
        left_drive = self.chance(0.5)
        dx0 = xa + 0.8 if left_drive else xb - 0.8 - drive_w
        setback, depth = self.u(2.5, 8.0), self.u(8.0, 12.0)
        self._lawn(xa, xb, s, b, HALF_Y)
        drive_col = pal.vary(self.rng, pal.CONCRETE if self.chance(0.6) else pal.BLOCK_PAVING, 0.06)
        self.paint.side_rect(dx0, dx0 + drive_w, s, b, b + setback + 6.0, GROUND, drive_col)
        self._front_boundary(xa, xb, s, b, (dx0 - 0.2, dx0 + drive_w + 0.2))
        hx0, hx1 = (dx0 + drive_w + 1.0, xb - 1.0) if left_drive else (xa + 1.0, dx0 - 1.0)
        if hx1 - hx0 > 5.0:
            hx1 = min(hx1, hx0 + self.u(8.0, 16.0)) if width > 18 else hx1
            wall_h = self.u(3.0, 12.0)  # eaves spread evenly over 3-12 m: each metre of height sees more roofs
            self.building(hx0, hx1, s * (b + setback), s * (b + setback + depth), wall_h, gable=self.chance(0.65))
        if self.chance(0.45):  # garage at the end of the driveway
            gq = b + setback + self.u(0.5, 2.0)
            wall = pal.pick(self.rng, pal.WALLS)
            self.out.box((dx0 - 0.3, s * gq, 0.0), (dx0 + drive_w + 0.3, s * (gq + 6.0), self.u(2.4, 4.5)),
                         BUILDING, wall, pal.pick(self.rng, pal.FLAT_ROOFS), tex=WALL, par=(9.0, 9.0, 0.0, 0.0))
        elif self.chance(0.7):  # a car on the driveway, a few metres back from the street
            self.car(dx0 + drive_w / 2, s * (b + self.u(1.5, setback)), along_x=False)
        self._yard_plants(xa, xb, s, b, setback, depth)
        self._yard_items(xa, xb, s, b + setback + depth + 1.0)
        back = b + setback + depth + self.u(10.0, 16.0)
        if back + 9.0 < HALF_Y and self.chance(0.6):  # a house of the next street, seen over the yards
            bx = self.u(xa + 0.5, max(xb - 10.0, xa + 1.0))
            self.building(bx, min(bx + self.u(8.0, 14.0), xb - 0.5), s * back, s * (back + self.u(8.0, 10.0)),
                          self.u(3.0, 15.0), gable=self.chance(0.7))
        if self.chance(0.35):  # shed in the back yard
            sx, sq = self.u(xa + 1.0, xb - 4.0), b + setback + depth + self.u(3.0, 12.0)
            self.out.box((sx, s * sq, 0.0), (sx + self.u(2.0, 3.5), s * (sq + self.u(2.0, 3.0)), self.u(2.0, 4.0)),
                         BUILDING, pal.pick(self.rng, pal.FENCES), pal.pick(self.rng, pal.ROOFS), tex=PLAIN)
        if self.chance(0.5):  # fence between plots
            style = (self.u(0.15, 0.3), self.u(0.5, 0.8), 1.0, float(self.chance(0.4)))
            self.fence_y(xa + 0.1, s * (b + 1.0), s * HALF_Y, self.u(1.4, 4.5), pal.pick(self.rng, pal.FENCES), style)
        self._bins(dx0 - 0.9, s, b)

    def _yard_plants(self, xa: float, xb: float, s: int, b: float, setback: float, depth: float) -> None:
        for _ in range(int(self.rng.integers(0, 3))):  # front yard trees
            self.tree(self.u(xa + 1.5, xb - 1.5), s * (b + self.u(1.5, max(setback - 1.0, 2.0))),
                      small=setback < 6.0)
        for _ in range(int(self.rng.integers(2, 7))):  # back yard trees
            self.tree(self.u(xa + 1.0, xb - 1.0), s * (b + setback + depth + self.u(2.0, 20.0)))
        for _ in range(int(self.rng.integers(2, 7))):  # bushes along the house and the plot
            self.bush(self.u(xa + 0.8, xb - 0.8), s * (b + self.u(0.8, setback + depth + 10.0)), self.u(0.4, 1.3))

    def _yard_items(self, xa: float, xb: float, s: int, q0: float) -> None:
        """Garden things behind a house: trampolines, tables, sheds' wood piles, play towers."""
        for _ in range(int(self.rng.choice([0, 1, 2, 3], p=[0.25, 0.35, 0.25, 0.15]))):
            x, q = self.u(xa + 1.5, xb - 1.5), q0 + self.u(1.0, 10.0)
            col = pal.pick(self.rng, pal.OTHERS)
            kind = int(self.rng.integers(0, 4))
            if kind == 0:
                self.out.cylinder(x, s * q, self.u(1.2, 1.9), 0.0, self.u(0.6, 0.9), OTHERS, (0.1, 0.1, 0.12), col)
            elif kind == 1:
                self.out.box((x, s * q, 0.0), (x + self.u(1.2, 2.0), s * (q + self.u(0.8, 1.2)), 0.75), OTHERS, col)
            elif kind == 2:
                self.out.box((x, s * q, 0.0), (x + 1.5, s * (q + 1.5), self.u(2.0, 3.0)), OTHERS, col,
                             pal.pick(self.rng, pal.ROOFS))
            else:
                self.out.ellipsoid((x, s * q, 0.0), (self.u(1.5, 2.5), self.u(1.2, 2.0), 1.1), OTHERS, col,
                                   tex=GLASS)

    def _bins(self, x: float, s: int, b: float) -> None:
        for k in range(int(self.rng.choice([0, 1, 2, 3], p=[0.15, 0.3, 0.35, 0.2]))):
            col = pal.pick(self.rng, pal.OTHERS[:3])
            q = b - 0.6
            self.out.box((x + 0.7 * k, s * q, 0.0), (x + 0.7 * k + 0.6, s * (q + 0.6), 1.05), OTHERS, col)

    def _shop(self, xa: float, xb: float, s: int, b: float) -> None:
        setback = self.u(0.5, 5.0)
        self.paint.side_rect(xa, xb, s, b, b + setback, GROUND, pal.vary(self.rng, pal.PAVING, 0.08))
        depth = self.u(12.0, 22.0)
        self.paint.side_rect(xa, xb, s, b + setback + depth, HALF_Y, GROUND, pal.vary(self.rng, pal.ASPHALT, 0.1))
        height = self.u(4.0, 20.0)
        self.building(xa + 0.5, xb - 0.5, s * (b + setback), s * (b + setback + depth), height, gable=False,
                      shop=True)
        for _ in range(int(self.rng.integers(0, 3))):  # units on the flat roof
            ux, uq = self.u(xa + 2.0, xb - 4.0), b + setback + self.u(2.0, depth - 4.0)
            self.out.box((ux, s * uq, height), (ux + self.u(1.0, 3.0), s * (uq + self.u(1.0, 3.0)),
                                                 height + self.u(0.6, 2.0)), OTHERS, pal.pick(self.rng, pal.METAL))
        if self.chance(0.7):  # sign board on the facade
            sx = self.u(xa + 1.0, xb - 5.0)
            q = b + setback
            self.out.box((sx, s * (q - 0.25), 3.2), (sx + self.u(2.0, 4.0), s * q, 4.0), OTHERS,
                         pal.pick(self.rng, pal.OTHERS[3:]))
        for _ in range(int(self.rng.integers(0, 3))):
            self.bench_or_planter(self.u(xa + 1.0, xb - 2.0), s, b + self.u(0.3, max(setback - 0.8, 0.4)))
        for _ in range(int(self.rng.integers(1, 4))):  # trees behind the shop
            self.tree(self.u(xa + 1.0, xb - 1.0), s * (b + setback + depth + self.u(3.0, 15.0)))
        for _ in range(int(self.rng.integers(0, 3))):  # cars in the rear car park
            self.car(self.u(xa + 2.0, xb - 2.0), s * (b + setback + depth + self.u(3.0, 12.0)), along_x=False)

    def _park(self, xa: float, xb: float, s: int, b: float) -> None:
        self._lawn(xa, xb, s, b, HALF_Y)
        path_x = self.u(xa + 2.0, xb - 4.0)
        gravel = pal.vary(self.rng, pal.GRAVEL, 0.08)
        self.paint.side_rect(path_x, path_x + self.u(1.5, 3.0), s, b, HALF_Y, GROUND, gravel)
        cross_q = b + self.u(6.0, 20.0)
        self.paint.side_rect(xa, xb, s, cross_q, cross_q + self.u(1.5, 2.5), GROUND, gravel)
        if self.chance(0.5):
            self._front_boundary(xa, xb, s, b, (path_x - 0.3, path_x + 3.3))
        for _ in range(int(self.rng.integers(6, 14))):
            self.tree(self.u(xa + 1.0, xb - 1.0), s * (b + self.u(2.0, HALF_Y - b - 2.0)))
        for _ in range(int(self.rng.integers(3, 9))):
            self.bush(self.u(xa + 0.5, xb - 0.5), s * (b + self.u(1.0, HALF_Y - b - 2.0)), self.u(0.5, 1.6))
        for _ in range(int(self.rng.integers(1, 4))):
            self.bench_or_planter(path_x - 1.2, s, b + self.u(2.0, 25.0))
        if self.chance(0.6):  # lamp post on the path
            self.lamp_post(path_x + 3.5, s * (b + self.u(3.0, 12.0)), self.u(3.5, 4.5))

    def _lot(self, xa: float, xb: float, s: int, b: float) -> None:
        paint = self.paint
        paint.side_rect(xa, xb, s, b, HALF_Y, GROUND, pal.vary(self.rng, pal.GRAVEL if self.chance(0.5) else
                                                               pal.DIRT, 0.08))
        for _ in range(int(self.rng.integers(2, 6))):  # weeds
            paint.ellipse(self.u(xa, xb), s * self.u(b, HALF_Y), self.u(1.0, 4.0), self.u(1.0, 3.0), PLANT,
                          pal.vary(self.rng, pal.MEADOW, 0.1))
        style = (self.u(0.15, 0.25), 0.5, 0.0, 1.0)
        gate = self.u(xa + 1.0, xb - 5.0)
        fence_col = pal.pick(self.rng, pal.FENCES[2:])
        height = self.u(1.8, 5.0)  # a lot's fence: up to 5 m, like the plots' boundaries
        self.fence_x(xa + 0.2, gate, s * (b + 0.2), height, fence_col, style)
        self.fence_x(gate + 4.0, xb - 0.2, s * (b + 0.2), height, fence_col, style)
        rows = b + self.u(3.0, 8.0)
        for x in np.arange(xa + 1.5, xb - 2.0, 2.8):
            if self.chance(0.45):
                self.car(float(x) + 1.0, s * (rows + 2.4), along_x=False)
        if self.chance(0.6):  # container or shed
            cx, cq = self.u(xa + 1.0, xb - 7.0), rows + self.u(7.0, 15.0)
            self.out.box((cx, s * cq, 0.0), (cx + 6.0, s * (cq + 2.4), self.u(2.5, 3.2)), BUILDING,
                         pal.pick(self.rng, pal.OTHERS[:5]), tex=PLAIN)
        for _ in range(int(self.rng.integers(0, 3))):
            self.tree(self.u(xa + 1.0, xb - 1.0), s * self.u(rows + 8.0, HALF_Y - 2.0))

    # --- objects --------------------------------------------------------------------------------------
    def building(self, x0: float, x1: float, y0: float, y1: float, height: float, *, gable: bool,
                 shop: bool = False) -> None:
        """A building with windows, a flat or stepped (gable-like) roof of another colour."""
        wall = pal.pick(self.rng, pal.WALLS, amount=0.05)
        roof = pal.pick(self.rng, pal.ROOFS if gable else pal.FLAT_ROOFS)
        spacing = self.u(2.4, 3.6)
        window = (spacing, self.u(2.8, 3.2), self.u(0.3, 0.55), 1.0 if shop else 0.0)
        self.out.box((x0, y0, 0.0), (x1, y1, height), BUILDING, wall, roof, tex=WALL, par=window)
        if not gable:
            if self.chance(0.6):  # parapet rim
                self.out.box((x0, y0, height), (x1, y1, height + 0.4), BUILDING, pal.darker(wall, 0.9), roof,
                             tex=PLAIN)
            return
        along_x = abs(x1 - x0) >= abs(y1 - y0)
        steps = int(self.rng.integers(3, 5))
        rise = self.u(1.2, 3.2)
        for k in range(steps):
            shrink = (k + 0.5) / steps * 0.5  # fraction of the half span removed at this step
            inset = -0.3 if k == 0 else 0.0
            if along_x:
                half = abs(y1 - y0) / 2
                mid = (y0 + y1) / 2
                lo = (x0 + inset, mid - half * (1 - shrink) + inset, height + k * rise / steps)
                hi = (x1 - inset, mid + half * (1 - shrink) - inset, height + (k + 1) * rise / steps)
            else:
                half = abs(x1 - x0) / 2
                mid = (x0 + x1) / 2
                lo = (mid - half * (1 - shrink) + inset, min(y0, y1) + inset, height + k * rise / steps)
                hi = (mid + half * (1 - shrink) - inset, max(y0, y1) - inset, height + (k + 1) * rise / steps)
            self.out.box(lo, hi, BUILDING, roof, roof, tex=ROOF)
        if self.chance(0.4):  # chimney
            cx, cy = self.u(min(x0, x1) + 1, max(x0, x1) - 1), self.u(min(y0, y1) + 1, max(y0, y1) - 1)
            self.out.box((cx, cy, height), (cx + 0.6, cy + 0.6, height + rise + 0.8), BUILDING,
                         pal.darker(wall, 0.7), tex=BRICK)

    def tree(self, x: float, y: float, small: bool = False, street: bool = False) -> None:
        """A tree: a trunk and one or two ellipsoid crowns; crown bottoms spread over 2-10 m (small: 1.8-5 m)."""
        if self.chance(0.18) and not street:  # conifer
            bottom, crown_h, radius = self.u(0.3, 2.0), self.u(5.0, 10.0), self.u(1.0, 2.0)
        else:
            bottom = self.u(1.8, 5.0) if small else self.u(2.0, 10.0)
            crown_h = self.u(2.5, 4.5) if small else self.u(3.5, 8.0)
            radius = self.u(1.5, 2.8) if small else self.u(2.2, 4.8)
        if street:  # the crown keeps clear of the route: the camera never flies into a tree
            low, high = route_band(self.p)
            gap = (y - high if y > 0 else low - y) - CROWN_CLEARANCE
            radius = min(radius, gap / CROWN_STRETCH[1])
        leaf = pal.pick(self.rng, pal.LEAVES, pal.LEAF_WEIGHTS, 0.10)
        trunk_r = float(np.clip(radius * 0.08, 0.1, 0.35))
        self.out.cylinder(x, y, trunk_r, 0.0, bottom + 0.3 * crown_h, PLANT, pal.vary(self.rng, pal.BARK_BROWN),
                          tex=BARK)
        cz = bottom + crown_h / 2
        self.out.ellipsoid((x, y, cz), (radius, radius * self.u(*CROWN_STRETCH), crown_h / 2), PLANT, leaf, tex=LEAF,
                           par=(self.u(0, 100), 0.0, 0.0, 0.0))
        if self.chance(0.4):
            r2 = radius * self.u(0.5, 0.75)
            off = radius - r2
            ox, oy = self.u(-off, off), self.u(-off, off) * (0.0 if street else 1.0)
            self.out.ellipsoid((x + ox, y + oy, cz + crown_h * self.u(0.15, 0.4)), (r2, r2, crown_h * 0.35), PLANT,
                               pal.vary(self.rng, leaf, 0.05), tex=LEAF, par=(self.u(0, 100), 0.0, 0.0, 0.0))

    def bush(self, x: float, y: float, r: float) -> None:
        self.out.ellipsoid((x, y, r * 0.55), (r, r * self.u(0.8, 1.2), r * self.u(0.6, 0.85)), PLANT,
                           pal.vary(self.rng, pal.HEDGE, 0.15), tex=LEAF, par=(self.u(0, 100), 0.0, 0.0, 0.0))

    def car(self, x: float, y: float, along_x: bool = True) -> None:
        """A parked car centred at (x, y): body and cabin boxes; a third are vans or trucks (2.0-3.5 m tall),
        whose sides stay in view above the height where a car's roof takes over."""
        kind = int(self.rng.choice(4, p=[0.45, 0.22, 0.18, 0.15]))
        length, width, body_h, cab_h, cab_frac = (
            (self.u(4.1, 4.8), self.u(1.72, 1.9), self.u(0.75, 0.9), self.u(0.5, 0.6), 0.55),
            (self.u(4.4, 4.9), self.u(1.8, 1.95), self.u(0.95, 1.05), self.u(0.65, 0.75), 0.62),
            (self.u(4.8, 5.6), self.u(1.9, 2.05), self.u(1.0, 1.1), self.u(1.0, 1.3), 0.78),
            (self.u(6.5, 8.0), self.u(2.2, 2.4), self.u(1.1, 1.3), self.u(1.7, 2.2), 0.7),
        )[kind]
        col = pal.pick(self.rng, pal.CARS, pal.CAR_WEIGHTS, 0.05)
        hl, hw = length / 2, width / 2
        ax, ay = (hl, hw) if along_x else (hw, hl)
        self.out.box((x - ax, y - ay, 0.0), (x + ax, y + ay, body_h), CAR, col, col, tex=CAR_BODY)
        cl = length * cab_frac / 2
        shift = -length * 0.06 * (1 if kind < 2 else -1)
        cx, cy = (x + shift, y) if along_x else (x, y + shift)
        bx, by = (cl, hw * 0.92) if along_x else (hw * 0.92, cl)
        cab_col = col if kind < 3 else pal.pick(self.rng, pal.CARS[:4])
        self.out.box((cx - bx, cy - by, body_h), (cx + bx, cy + by, body_h + cab_h), CAR, cab_col, cab_col,
                     tex=CAR_CABIN if kind < 3 else PLAIN)

    def lamp_post(self, x: float, y: float, height: float) -> None:
        self.out.cylinder(x, y, 0.07, 0.0, height, POLE, pal.pick(self.rng, pal.METAL))
        self.out.ellipsoid((x, y, height + 0.2), (0.22, 0.22, 0.3), POLE, (0.9, 0.9, 0.85), tex=LAMP)

    def bench_or_planter(self, x: float, s: int, q: float) -> None:
        if self.chance(0.6):
            col = pal.pick(self.rng, pal.OTHERS[5:6] + pal.METAL)
            self.out.box((x, s * q, 0.0), (x + 1.8, s * (q + 0.5), 0.45), OTHERS, col)
            self.out.box((x, s * (q + 0.4), 0.45), (x + 1.8, s * (q + 0.5), 0.9), OTHERS, col)
        else:
            self.out.box((x, s * q, 0.0), (x + 1.0, s * (q + 1.0), 0.6), OTHERS, pal.pick(self.rng, pal.OTHERS[2:3]))
            self.bush(x + 0.5, s * (q + 0.5), 0.55)

    # --- along the street -----------------------------------------------------------------------------
    def _street_furniture(self, side_index: int, s: int, crossing: tuple[float, float] | None) -> None:
        p = self.p
        rh, v, b = p.road_half, p.verge[side_index], p.boundary(side_index)
        phase = p.light_phase + side_index * p.light_spacing / 2
        first = np.ceil((self.x0 - phase) / p.light_spacing) * p.light_spacing + phase
        for x in np.arange(first, self.x1, p.light_spacing):
            self.street_light(float(x), s, rh + 0.45)
        if side_index == p.utility_side:
            for x in np.arange(self.x0 + self.u(0, 30), self.x1, self.u(45, 60)):
                self.utility_pole(float(x), s, b - 0.4)
        if v >= 1.2 and p.verge_grass[side_index]:  # street trees in the verge
            for x in np.arange(self.x0 + self.u(1, 6), self.x1, self.u(7.0, 12.0)):
                if self._clear_of(crossing, float(x), 3.0) and self.chance(0.9):
                    self.tree(float(x), s * (rh + v / 2 + 0.1), street=True)
        if v >= 1.2 and self.chance(0.3):
            self._verge_hedge(side_index, s, crossing)
        for _ in range(int(self.rng.integers(1, 5))):  # signs, hydrants, bins, shelters on the sidewalk
            x = self.u(self.x0, self.x1)
            if self._clear_of(crossing, x, 1.0):
                self.sidewalk_item(x, s, rh + v + 0.5)
        if crossing is not None:
            self.sign(crossing[0] - 1.5, s, rh + 0.6)

    def _verge_hedge(self, side_index: int, s: int, crossing: tuple[float, float] | None) -> None:
        """A clipped hedge along the verge, with gaps: it hides the sidewalk and yards at low heights."""
        q = self.p.road_half + 0.45
        height, depth = self.u(1.0, 5.0), self.u(0.6, 0.9)
        colour = pal.vary(self.rng, pal.HEDGE, 0.1)
        for xa, xb in self._segments(crossing, side_index):
            x = xa + 1.0
            while x < xb - 3.0:
                length = min(self.u(8.0, 18.0), xb - 1.0 - x)
                self.out.box((x, s * q, 0.0), (x + length, s * (q + depth), height), PLANT, colour, tex=LEAF)
                x += length + self.u(1.5, 3.0)

    @staticmethod
    def _clear_of(crossing: tuple[float, float] | None, x: float, margin: float) -> bool:
        return crossing is None or not (crossing[0] - margin - 3.0 <= x <= crossing[1] + margin + 3.0)

    def street_light(self, x: float, s: int, q: float) -> None:
        p = self.p
        h = p.light_height
        self.out.cylinder(x, s * q, 0.09, 0.0, h, POLE, p.light_colour)
        self.out.box((x - 0.06, s * (q - 1.8), h - 0.15), (x + 0.06, s * q, h - 0.03), POLE, p.light_colour)
        self.out.box((x - 0.3, s * (q - 2.1), h - 0.3), (x + 0.3, s * (q - 1.5), h - 0.1), POLE,
                     p.light_colour, tex=LAMP)

    def utility_pole(self, x: float, s: int, q: float) -> None:
        h = self.u(9.0, 10.5)
        self.out.cylinder(x, s * q, 0.15, 0.0, h, POLE, pal.vary(self.rng, pal.WOOD_POLE, 0.08), tex=BARK)
        self.out.box((x - 0.07, s * (q - 1.0), h - 0.8), (x + 0.07, s * (q + 1.0), h - 0.65), POLE,
                     pal.vary(self.rng, pal.WOOD_POLE, 0.08))

    def sign(self, x: float, s: int, q: float) -> None:
        h = self.u(2.2, 2.8)
        self.out.cylinder(x, s * q, 0.045, 0.0, h, POLE, pal.METAL[0])
        col = pal.pick(self.rng, ((0.10, 0.25, 0.65), (0.75, 0.10, 0.10), (0.90, 0.90, 0.90), (0.90, 0.75, 0.1)))
        self.out.box((x - 0.04, s * q - 0.35, h - 0.1), (x + 0.04, s * q + 0.35, h + 0.6), OTHERS, col)

    def sidewalk_item(self, x: float, s: int, q: float) -> None:
        kind = int(self.rng.choice(5, p=[0.3, 0.25, 0.2, 0.15, 0.1]))
        if kind == 0:
            self.sign(x, s, q)
        elif kind == 1:  # hydrant
            self.out.cylinder(x, s * q, 0.16, 0.0, 0.7, OTHERS, pal.pick(self.rng, pal.OTHERS[3:5]))
        elif kind == 2:
            self.out.cylinder(x, s * q, 0.3, 0.0, 0.95, OTHERS, pal.pick(self.rng, pal.OTHERS[:3]))
        elif kind == 3:  # bus shelter or kiosk, its roof at 2.4-4 m (not all at one height the camera passes)
            top = self.u(2.4, 4.0)
            self.out.box((x, s * (q + 0.2), 0.0), (x + 3.5, s * (q + 1.6), top), OTHERS, (0.55, 0.62, 0.65),
                         (0.35, 0.36, 0.38), tex=GLASS)
        else:  # electrical cabinet
            self.out.box((x, s * q, 0.0), (x + 0.9, s * (q + 0.5), 1.3), OTHERS, pal.pick(self.rng, pal.METAL))

    def _parked_cars(self, side_index: int, s: int, crossing: tuple[float, float] | None) -> None:
        # Few cars on the right (the camera's lane side, a couple of metres away: their roofs come into
        # view between 1.5 and 3 m and would dominate the change over the lowest heights), more across;
        # more stand on driveways, farther back, where the roofs come into view more gradually.
        # (Measured by benchmarks/ground_only_curve.py: these shares and the heights of hedges, fences, walls,
        # shelters and vans keep every Ground-only step of the default street under 10 %.)
        if not self.chance(0.12 if s < 0 else 0.45):
            return
        q = self.p.road_half - self.p.parking / 2 - 0.1
        x = self.x0 + self.u(0.0, 6.0)
        while x < self.x1 - 3.0:
            if self._clear_of(crossing, x, 2.0) and self.chance(0.2 if s < 0 else 0.3):
                self.car(x + 2.5, s * q + self.u(-0.15, 0.15), along_x=True)
            x += self.u(5.6, 8.0)

    def _backdrop(self, s: int) -> None:
        """A belt of big trees beyond the plots, so the distance is not an empty plain."""
        for x in np.arange(self.x0 + self.u(0, 5), self.x1, self.u(5.0, 9.0)):
            q = HALF_Y + self.u(2.0, 12.0)
            r = self.u(3.0, 6.0)
            col = pal.pick(self.rng, pal.LEAVES, pal.LEAF_WEIGHTS, 0.1)
            bottom = self.u(1.0, 8.0)
            ch = self.u(6.0, 12.0)
            self.out.ellipsoid((float(x), s * q, bottom + ch / 2), (r, r, ch / 2), PLANT, col, tex=LEAF,
                               par=(self.u(0, 100), 0.0, 0.0, 0.0))
            self.out.cylinder(float(x), s * q, 0.3, 0.0, bottom + 1.0, PLANT, pal.BARK_BROWN, tex=BARK)
