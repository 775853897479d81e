"""The single-terrain arenas: platforms, hurdles, stairs or a heightfield patch along +x.

Each is a :class:`TerrainCourse` of its one terrain, redrawn every episode from a config that
``set_difficulty`` (the curriculum) may change; keywords override the config's fields.
"""

from __future__ import annotations

import abc
import dataclasses

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.course import TerrainCourse
from loco_suite.arenas.layouts import stairs_flight_rises_m
from loco_suite.arenas.terrain_kinds import KINDS, TerrainConfig


class SingleTerrain(TerrainCourse, abc.ABC):
    """A course of the terrain ``TERRAIN_NAME`` alone, after a flat run-up."""

    def _build(self, config: TerrainConfig | None = None, *, name: str | None = None,
               ground: GroundConfig = GroundConfig(),
               random_state: int | np.random.RandomState = 0, **overrides) -> None:
        super()._build(name=name or self.TERRAIN_NAME, ground=ground)
        config = config or KINDS[self.TERRAIN_NAME].config_type()
        self._config = dataclasses.replace(config, **overrides)
        self._build_course({self.TERRAIN_NAME: self._config}, random_state)

    @property
    def config(self) -> TerrainConfig:
        """The config the next drawn episode follows."""
        return self._config

    def set_difficulty(self, level_height_m: float) -> None:
        """Obstacles are level_height_m high from the next drawn episode on (see ``KINDS``)."""
        self._config = KINDS[self.TERRAIN_NAME].with_height(self._config, level_height_m)

    def _next_episode(self, random_state: np.random.RandomState) -> tuple[str, TerrainConfig]:
        return self.TERRAIN_NAME, self._config


class Platforms(SingleTerrain):
    """Raised platforms (the paper's training terrain and its platform test course)."""

    TERRAIN_NAME = "platforms"


class Hurdles(SingleTerrain):
    """Narrow full-width bars that a short look-ahead barely sees."""

    TERRAIN_NAME = "hurdles"


class Stairs(SingleTerrain):
    """Flights that climb n_steps rises to a landing and descend n_steps rises, one
    ground-standing box per tread."""

    TERRAIN_NAME = "stairs"

    def flight_rises_m(self) -> np.ndarray:
        """Rise (m) of each flight in the current (or prepared) episode."""
        return stairs_flight_rises_m(self._config, self._tops_m)


class Heightfield(SingleTerrain):
    """A patch of square cells, each raised by its own random height. MuJoCo interpolates
    between samples, so each cell gets 2 x 2 samples (as the paper's PyBullet code): flat tops
    joined by ramps."""

    TERRAIN_NAME = "heightfield"
