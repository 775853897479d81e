"""Raised platforms (paper's training terrain and its platform test course)."""

from __future__ import annotations

import dataclasses

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena
from loco_suite.arenas.layouts import platforms_layout, platforms_tops_m
from loco_suite.arenas.terrain_configs import PlatformsConfig


class Platforms(BoxCourseArena):
    """Raised platforms along +x; see :class:`PlatformsConfig` (keywords override its fields)."""

    TERRAIN_NAME = "platforms"

    def _build(self, config: PlatformsConfig | None = None, *, name: str = "platforms",
               ground: GroundConfig = GroundConfig(),
               random_state: int | np.random.RandomState = 0, **overrides) -> None:
        super()._build(name=name, ground=ground)
        self._config = dataclasses.replace(config or PlatformsConfig(), **overrides)
        self._build_boxes(platforms_layout(self._config), random_state)

    @property
    def config(self) -> PlatformsConfig:
        return self._config

    def set_difficulty(self, level_height_m: float) -> None:
        """All platforms rise level_height_m from the next episode on (curriculum)."""
        self._config = dataclasses.replace(
            self._config, rises_m=(level_height_m,) * len(self._config.rises_m))

    def _draw_tops_m(self, random_state: np.random.RandomState) -> np.ndarray:
        return platforms_tops_m(self._config, random_state)
