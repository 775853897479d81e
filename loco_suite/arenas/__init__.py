"""Arenas: flat ground and procedurally generated terrains."""

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.flat import Flat

__all__ = ["TERRAIN_GEOM_GROUP", "Flat", "GroundConfig", "LocoArena"]
