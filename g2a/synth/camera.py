"""The camera (90 degree horizontal field of view, fixed downward pitch) and the route it follows."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from g2a.synth.street import StreetParams

HFOV_DEG = 90.0
PITCH_DEG = 10.0  # downward, the same at every height
STEP = 1.5  # metres between consecutive frames along the route
ROUTE_START = 15.0
# The route sways by +-ROUTE_SWAY m about a line ROUTE_OFFSET m left of the right lane's centre (parked cars,
# turns), and the heading by +-ROUTE_YAW_DEG: the kerbs reach the lowest image rows at a different height in
# each frame, not at one height for the whole route.
ROUTE_SWAY = 1.9
ROUTE_OFFSET = 0.5
ROUTE_YAW_DEG = 10.0


@dataclass(frozen=True)
class Pose:
    x: float
    y: float
    z: float
    yaw: float  # radians, 0 = looking along +x


def route_pose(params: StreetParams, k: int, height: float) -> Pose:
    """Pose of frame k at `height`: x, y and yaw depend on k only, so every height shares the route."""
    x = ROUTE_START + STEP * k
    phase = params.route_phase
    y = route_centre(params) + ROUTE_SWAY * np.sin(x / 29.0 + phase)
    yaw = np.radians(ROUTE_YAW_DEG) * np.sin(x / 37.0 + 1.7 * phase)
    return Pose(float(x), float(y), float(height), float(yaw))


def route_centre(params: StreetParams) -> float:
    """The y the route sways about: ROUTE_OFFSET left of the centre of the right driving lane."""
    return -(params.road_half - params.parking) / 2 + ROUTE_OFFSET


def route_band(params: StreetParams) -> tuple[float, float]:
    """The lowest and highest y the route reaches (objects over the road must keep clear of it)."""
    centre = route_centre(params)
    return centre - ROUTE_SWAY, centre + ROUTE_SWAY


class Camera:
    """Pixel rays of a pinhole camera pitched down by PITCH_DEG."""

    def __init__(self, height: int, width: int) -> None:
        self.height, self.width = height, width
        self.focal = (width / 2) / np.tan(np.radians(HFOV_DEG) / 2)
        pitch = np.radians(PITCH_DEG)
        self.forward0 = np.array([np.cos(pitch), 0.0, -np.sin(pitch)])
        self.right0 = np.array([0.0, -1.0, 0.0])
        self.up0 = np.cross(self.right0, self.forward0)
        u = np.arange(width) + 0.5 - width / 2
        v = np.arange(height) + 0.5 - height / 2
        d = (self.focal * self.forward0[None, None, :] + u[None, :, None] * self.right0[None, None, :]
             - v[:, None, None] * self.up0[None, None, :])
        self._dirs0 = d / np.linalg.norm(d, axis=-1, keepdims=True)

    def basis(self, yaw: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Forward, right and up unit vectors for a yaw."""
        return tuple(_yawed(v, yaw) for v in (self.forward0, self.right0, self.up0))  # type: ignore[return-value]

    def rays(self, yaw: float) -> np.ndarray:
        """Unit ray directions (H, W, 3) in world coordinates."""
        return _yawed(self._dirs0, yaw)


def _yawed(v: np.ndarray, yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty_like(v)
    out[..., 0] = c * v[..., 0] - s * v[..., 1]
    out[..., 1] = s * v[..., 0] + c * v[..., 1]
    out[..., 2] = v[..., 2]
    return out
