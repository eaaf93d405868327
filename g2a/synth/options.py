"""Options of the synthetic street generator (the `synth:` block of a data set in the config)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from g2a.errors import ConfigError
from g2a.synth.render import VIEW_DISTANCE

if TYPE_CHECKING:
    from g2a.data.spec import DatasetSpec

_KEYS = ("seed", "frames_per_height", "test_frames", "resolution", "view_distance", "workers")


@dataclass(frozen=True)
class SynthOptions:
    """How much to render and how: every field maps to one key of the config's `synth:` block."""

    seed: int = 0
    frames_per_height: int = 200
    test_frames: int = 200
    resolution: tuple[int, int] = (96, 160)  # (H, W) rendered
    view_distance: float = VIEW_DISTANCE  # metres: objects farther are not drawn (the ground or sky behind shows)
    workers: int = 1  # processes; the work is split over sequences (and chunks of frames)

    def __post_init__(self) -> None:
        height, width = self.resolution
        checks = {
            "seed": self.seed >= 0,
            "frames_per_height": self.frames_per_height >= 1,
            "test_frames": self.test_frames >= 0,
            "resolution": height >= 8 and width >= 8,
            "view_distance": self.view_distance > 0,
            "workers": self.workers >= 1,
        }
        for key, ok in checks.items():
            if not ok:
                raise ConfigError(f"synth.{key} is {getattr(self, key)!r}", fix="see config/config.yaml")

    def check_renders(self, spec: DatasetSpec) -> None:
        """ConfigError where these options leave out what the data set lists: no test frames for its test list
        (the config's check and `g2a synth --test-frames` both ask; `generate` itself renders what it is told)."""
        if self.test_frames == 0 and spec.test is not None:
            raise ConfigError(f"datasets.{spec.name}.synth.test_frames is 0, so no test sequence is rendered, but the "
                              "data set has a test list to prepare and evaluate on",
                              fix="give it test: null as well (no test sequence, no Table 5), or 1 test frame or more")

    @classmethod
    def from_config(cls, d: dict[str, Any]) -> SynthOptions:
        """Options from a config `synth:` mapping; missing keys keep their defaults."""
        unknown = sorted(set(d) - set(_KEYS))
        if unknown:
            raise ConfigError(f"unknown synth option(s) {', '.join(unknown)}", fix=f"use {', '.join(_KEYS)}")
        kw: dict[str, Any] = {k: int(d[k]) for k in ("seed", "frames_per_height", "test_frames", "workers")
                              if k in d}
        if "resolution" in d:
            res = tuple(int(v) for v in d["resolution"])
            if len(res) != 2:
                raise ConfigError(f"synth.resolution is {d['resolution']!r}", fix="give [H, W]")
            kw["resolution"] = (res[0], res[1])
        if "view_distance" in d:
            kw["view_distance"] = float(d["view_distance"])
        return cls(**kw)

    def replace(self, **kw: Any) -> SynthOptions:
        """A copy with some fields changed."""
        if "resolution" in kw:
            kw["resolution"] = (int(kw["resolution"][0]), int(kw["resolution"][1]))
        return dataclasses.replace(self, **kw)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (the config's `synth:` form)."""
        d = dataclasses.asdict(self)
        d["resolution"] = list(self.resolution)
        return d
