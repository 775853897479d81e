"""Hurdles: narrow full-width bars that a short look-ahead barely sees."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena, check_height_range, check_positive
from loco_suite.arenas.layouts import hurdles_layout, hurdles_tops_m


@dataclass(frozen=True)
class HurdlesConfig:
    """Hurdles (paper, "Terrain Descriptions").

    Hurdle i spans x in [first_x_m + i spacing_m, ... + run_m): by default 8 bars 0.06 m deep
    (the paper; its code used 0.12 m) every 2 m from x = 1.5 m to 15.56 m, each
    U(height_range_m) = U(0.03, 0.06) m high, drawn independently per hurdle and episode
    (the paper's figures; the code went to 0.08 m, the paper's tests to 0.11 m).
    height_m, when set, fixes every hurdle's height instead (evaluation, curriculum).
    """

    height_range_m: tuple[float, float] = (0.03, 0.06)
    height_m: float | None = None
    run_m: float = 0.06
    spacing_m: float = 2.0
    n_hurdles: int = 8
    first_x_m: float = 1.5
    width_m: float = 20.0
    friction: float = 0.5

    def __post_init__(self) -> None:
        check_height_range("height_range_m", self.height_range_m)
        if self.height_m is not None:
            check_positive("height_m", self.height_m)
        for name in ("run_m", "width_m", "friction"):
            check_positive(name, getattr(self, name))
        if not self.spacing_m > self.run_m:
            raise ValueError(f"spacing_m must be > run_m = {self.run_m} (got {self.spacing_m})")
        if self.n_hurdles < 1:
            raise ValueError(f"n_hurdles must be >= 1 (got {self.n_hurdles})")
        if self.first_x_m < 0:
            raise ValueError(f"first_x_m must be >= 0 (got {self.first_x_m})")


class Hurdles(BoxCourseArena):
    """A row of hurdles along +x; see :class:`HurdlesConfig`.

    ``Hurdles(height_m=0.06)`` overrides config fields by keyword.
    """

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
