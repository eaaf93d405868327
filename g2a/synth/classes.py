"""Class ids of the synthetic street (the AirSim-Drone order) and the pixel shares it aims at."""

from __future__ import annotations

PLANT, BUILDING, ROAD, SKY, CAR, GROUND, FENCE, POLE, OTHERS = range(9)
NUM_CLASSES = 9
CLASS_NAMES = ("Plant", "Building", "Road", "Sky", "Car", "Ground", "Fence", "Pole", "Others")

# Pixel shares of AirSim-Drone over the whole data set (the paper's per-category table).
TARGET_SHARES = {
    "Plant": 0.375, "Sky": 0.210, "Road": 0.186, "Building": 0.105, "Ground": 0.089,
    "Others": 0.012, "Fence": 0.011, "Car": 0.010, "Pole": 0.002,
}
