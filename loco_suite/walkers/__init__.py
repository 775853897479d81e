"""Walkers: the Unitree A1 composer entity and its ray heightmap."""

from loco_suite.walkers.a1 import A1, ACTION_OFFSET_POSE_RAD, LEG_NAMES, STAND_POSE_RAD
from loco_suite.walkers.heightmap import HeightmapScanner, RayGridConfig

__all__ = [
    "A1", "ACTION_OFFSET_POSE_RAD", "LEG_NAMES", "STAND_POSE_RAD", "HeightmapScanner",
    "RayGridConfig",
]
