"""Raised platforms (paper's training terrain and its platform test course)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena, check_positive
from loco_suite.arenas.layouts import platforms_layout, platforms_tops_m


@dataclass(frozen=True)
class PlatformsConfig:
    """Raised platforms (paper's training terrain; defaults from the paper's code).

    Platform i spans x in [first_x_m + i spacing_m, first_x_m + i spacing_m + length_m) and
    rises rises_m[i] above the ground: by default 0.02, 0.05, 0.07 m (curriculum levels 1-3),
    at x = 1.5-3.5, 5.5-7.5, 9.5-11.5 m, after a flat 1.5 m run-up from the start at x = 0.
    The paper tests up to 0.11 m. friction 0.5 is the paper code's terrain friction.
    """

    rises_m: tuple[float, ...] = (0.02, 0.05, 0.07)
    length_m: float = 2.0
    spacing_m: float = 4.0
    first_x_m: float = 1.5
    width_m: float = 20.0
    friction: float = 0.5

    def __post_init__(self) -> None:
        if not self.rises_m:
            raise ValueError("rises_m must be a non-empty tuple of heights > 0")
        for rise in self.rises_m:
            check_positive("every rise in rises_m", rise)
        for name in ("length_m", "width_m", "friction"):
            check_positive(name, getattr(self, name))
        if not self.spacing_m > self.length_m:
            raise ValueError(f"spacing_m must be > length_m = {self.length_m} "
                             f"(got {self.spacing_m})")
        if self.first_x_m < 0:
            raise ValueError(f"first_x_m must be >= 0 (got {self.first_x_m})")


class Platforms(BoxCourseArena):
    """Raised platforms one after another along +x; see :class:`PlatformsConfig`.

    ``Platforms(rises_m=(0.09,) * 3)`` overrides config fields by keyword.
    """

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
