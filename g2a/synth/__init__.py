"""Procedural AirSim-like street: a numpy ray caster that writes the AirSim-Drone layout.

`generate(root, spec, options)` renders every height of the data set along the same route of one world
(only the camera height changes) and a random-height test sequence from another world.
"""

from g2a.synth.options import SynthOptions
from g2a.synth.writer import generate

__all__ = ["SynthOptions", "generate"]
