"""Arenas: flat ground and procedurally generated terrains, and their configs."""

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.course import TerrainCourse
from loco_suite.arenas.flat import Flat
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)
from loco_suite.arenas.terrains import Heightfield, Hurdles, Platforms, SingleTerrain, Stairs

__all__ = [
    "TERRAIN_GEOM_GROUP", "Flat", "GroundConfig", "Heightfield", "HeightfieldConfig", "Hurdles",
    "HurdlesConfig", "LocoArena", "Platforms", "PlatformsConfig", "SingleTerrain", "Stairs",
    "StairsConfig", "TerrainCourse",
]
