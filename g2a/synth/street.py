"""World-level parameters of one synthetic street (shared by every tile of a world)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2a.synth import palette as pal

TILE = 60.0  # metres of street per tile along x (tiles are generated independently and cached)
RES = 0.1  # metres per ground raster cell
HALF_Y = 56.0  # the ground raster spans y in [-HALF_Y, HALF_Y); beyond it lies meadow
NX = int(round(TILE / RES))
NY = int(round(2 * HALF_Y / RES))


@dataclass(frozen=True)
class StreetParams:
    """Layout and lighting constants of one world. Side index 0 is the right side (y < 0), 1 the left."""

    road_half: float  # half width of the road (a wide lane plus a parking strip each way)
    verge: tuple[float, float]  # verge width between the road and the sidewalk, per side
    verge_grass: tuple[bool, bool]  # grass (Plant) or gravel (Ground) verge
    sidewalk: tuple[float, float]  # sidewalk width per side
    marking: pal.Colour  # centre line colour
    asphalt: pal.Colour
    light_spacing: float  # street lights: spacing along x, phase, height
    light_phase: float
    light_height: float
    light_colour: pal.Colour
    utility_side: int  # side index carrying wooden utility poles (-1: none)
    sun: tuple[float, float, float]  # unit vector toward the sun
    sky_zenith: pal.Colour
    sky_horizon: pal.Colour
    fog_distance: float  # metres at which haze reaches 1 - 1/e
    route_phase: float  # phase of the camera's gentle yaw and lateral wobble
    parking: float = 1.8  # width of the parking strip at each road edge

    @staticmethod
    def draw(rng: np.random.Generator) -> StreetParams:
        """Parameters of a new world."""
        elevation, azimuth = np.radians(rng.uniform(38, 58)), rng.uniform(0, 2 * np.pi)
        sun = (np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation))
        verge = tuple(float(rng.choice([0.0, rng.uniform(1.5, 3.0)], p=[0.15, 0.85])) for _ in range(2))
        return StreetParams(
            road_half=float(rng.uniform(5.4, 6.4)),  # wide lanes: the kerbs enter the lowest rows over 3-6 m
            verge=(verge[0], verge[1]),
            verge_grass=(bool(rng.random() < 0.9), bool(rng.random() < 0.9)),
            sidewalk=(float(rng.uniform(1.3, 2.2)), float(rng.uniform(1.3, 2.2))),
            marking=pal.MARKING_YELLOW if rng.random() < 0.4 else pal.MARKING_WHITE,
            asphalt=pal.vary(rng, pal.ASPHALT, 0.08),
            light_spacing=float(rng.uniform(45, 60)),
            light_phase=float(rng.uniform(0, 50)),
            light_height=float(rng.uniform(6.0, 8.0)),
            light_colour=pal.pick(rng, pal.METAL, amount=0.04),
            utility_side=int(rng.integers(0, 2)) if rng.random() < 0.5 else -1,
            sun=(float(sun[0]), float(sun[1]), float(sun[2])),
            sky_zenith=pal.vary(rng, (0.30, 0.50, 0.82), 0.05),
            sky_horizon=pal.vary(rng, (0.76, 0.82, 0.88), 0.03),
            fog_distance=float(rng.uniform(120, 170)),
            route_phase=float(rng.uniform(0, 2 * np.pi)),
        )

    def boundary(self, side: int) -> float:
        """Distance |y| of the property line (end of the sidewalk) on a side."""
        return self.road_half + self.verge[side] + self.sidewalk[side]
