"""Arenas: flat ground and procedurally generated terrains, and their configs."""

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.box_course import BoxCourseArena
from loco_suite.arenas.flat import Flat
from loco_suite.arenas.heightfield import Heightfield
from loco_suite.arenas.hurdles import Hurdles
from loco_suite.arenas.platforms import Platforms
from loco_suite.arenas.stairs import Stairs
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)

__all__ = [
    "TERRAIN_GEOM_GROUP", "BoxCourseArena", "Flat", "GroundConfig", "Heightfield",
    "HeightfieldConfig", "Hurdles", "HurdlesConfig", "LocoArena", "Platforms", "PlatformsConfig",
    "Stairs", "StairsConfig",
]
