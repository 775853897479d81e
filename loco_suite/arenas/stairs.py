"""Stairs: flights that climb n_steps rises to a landing and descend n_steps rises."""

from __future__ import annotations

import dataclasses

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena
from loco_suite.arenas.layouts import stairs_flight_rises_m, stairs_layout, stairs_tops_m
from loco_suite.arenas.terrain_configs import StairsConfig


class Stairs(BoxCourseArena):
    """Staircases along +x, one ground-standing box per tread; see :class:`StairsConfig`."""

    TERRAIN_NAME = "stairs"

    def _build(self, config: StairsConfig | None = None, *, name: str = "stairs",
               ground: GroundConfig = GroundConfig(),
               random_state: int | np.random.RandomState = 0, **overrides) -> None:
        super()._build(name=name, ground=ground)
        self._config = dataclasses.replace(config or StairsConfig(), **overrides)
        self._build_boxes(stairs_layout(self._config), random_state)

    @property
    def config(self) -> StairsConfig:
        return self._config

    def set_difficulty(self, level_height_m: float) -> None:
        """Every flight's rise is level_height_m from the next episode on (curriculum)."""
        self._config = dataclasses.replace(self._config, rise_m=level_height_m)

    def flight_rises_m(self) -> np.ndarray:
        """Rise (m) of each flight in the current (or prepared) episode."""
        return stairs_flight_rises_m(self._config, self._tops_m)

    def _draw_tops_m(self, random_state: np.random.RandomState) -> np.ndarray:
        return stairs_tops_m(self._config, random_state)
