"""Stairs: flights that climb n_steps rises to a landing and descend n_steps rises."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.box_course import BoxCourseArena, check_height_range, check_positive
from loco_suite.arenas.layouts import stairs_flight_rises_m, stairs_layout, stairs_tops_m


@dataclass(frozen=True)
class StairsConfig:
    """Up-and-down staircases (paper, "Terrain Descriptions").

    A flight climbs n_steps rises of one common height (treads run_m deep at 1, 2, ...,
    n_steps - 1 rises), crosses a landing landing_m long at n_steps rises, and descends the
    same way. Defaults: 5 steps (the paper; its code used 10) with 0.3 m runs, a 1 m landing,
    so a flight is 2 * 4 * 0.3 + 1 = 3.4 m long; 3 flights with 2 m of flat ground between,
    the first at x = 1.5 m (flights at 1.5-4.9, 6.9-10.3, 12.3-15.7 m). Each flight's rise is
    drawn from U(rise_range_m) = U(0.03, 0.07) m every episode (the paper trains up to
    0.07 m and tests up to 0.09 m); rise_m, when set, fixes every flight's rise instead.
    """

    n_steps: int = 5
    run_m: float = 0.3
    rise_range_m: tuple[float, float] = (0.03, 0.07)
    rise_m: float | None = None
    landing_m: float = 1.0
    n_flights: int = 3
    gap_m: float = 2.0
    first_x_m: float = 1.5
    width_m: float = 20.0
    friction: float = 0.5

    def __post_init__(self) -> None:
        check_height_range("rise_range_m", self.rise_range_m)
        if self.rise_m is not None:
            check_positive("rise_m", self.rise_m)
        for name in ("run_m", "landing_m", "width_m", "friction"):
            check_positive(name, getattr(self, name))
        for name in ("n_steps", "n_flights"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1 (got {getattr(self, name)})")
        if self.gap_m < 0:
            raise ValueError(f"gap_m must be >= 0 (got {self.gap_m})")
        if self.first_x_m < 0:
            raise ValueError(f"first_x_m must be >= 0 (got {self.first_x_m})")

    @property
    def flight_length_m(self) -> float:
        """Length (m) of one flight along x, from its first riser to its last."""
        return 2 * (self.n_steps - 1) * self.run_m + self.landing_m

    @property
    def rises_per_box(self) -> np.ndarray:
        """Top of each box of one flight, in rises: 1, ..., n, ..., 1."""
        up = np.arange(1, self.n_steps + 1)
        return np.concatenate([up, up[-2::-1]]).astype(float)


class Stairs(BoxCourseArena):
    """Staircases one after another along +x; see :class:`StairsConfig`.

    Each tread and the landing is one box standing on the ground (no overlaps, no hidden
    coplanar seams). ``Stairs(rise_m=0.09)`` overrides config fields by keyword.
    """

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
