"""Arenas: flat ground and procedurally generated terrains, and the training curriculum."""

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.box_course import BoxCourseArena
from loco_suite.arenas.curriculum import Curriculum, CurriculumConfig, crossed_obstacle
from loco_suite.arenas.flat import Flat
from loco_suite.arenas.heightfield import Heightfield, HeightfieldConfig
from loco_suite.arenas.hurdles import Hurdles, HurdlesConfig
from loco_suite.arenas.platforms import Platforms, PlatformsConfig
from loco_suite.arenas.stairs import Stairs, StairsConfig

__all__ = [
    "TERRAIN_GEOM_GROUP", "BoxCourseArena", "Curriculum", "CurriculumConfig", "Flat",
    "GroundConfig", "Heightfield", "HeightfieldConfig", "Hurdles", "HurdlesConfig", "LocoArena",
    "Platforms", "PlatformsConfig", "Stairs", "StairsConfig", "crossed_obstacle",
]
