"""Hurdles: narrow full-width bars that a short look-ahead barely sees."""

from __future__ import annotations

import dataclasses

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena
from loco_suite.arenas.layouts import hurdles_layout, hurdles_tops_m
from loco_suite.arenas.terrain_configs import HurdlesConfig


class Hurdles(BoxCourseArena):
    """A row of hurdles along +x; see :class:`HurdlesConfig` (keywords override its fields)."""

    TERRAIN_NAME = "hurdles"

    def _build(self, config: HurdlesConfig | None = None, *, name: str = "hurdles",
               ground: GroundConfig = GroundConfig(),
               random_state: int | np.random.RandomState = 0, **overrides) -> None:
        super()._build(name=name, ground=ground)
        self._config = dataclasses.replace(config or HurdlesConfig(), **overrides)
        self._build_boxes(hurdles_layout(self._config), random_state)

    @property
    def config(self) -> HurdlesConfig:
        return self._config

    def set_difficulty(self, level_height_m: float) -> None:
        """Every hurdle is level_height_m high from the next episode on."""
        self._config = dataclasses.replace(self._config, height_m=level_height_m)

    def _draw_tops_m(self, random_state: np.random.RandomState) -> np.ndarray:
        return hurdles_tops_m(self._config, random_state)
