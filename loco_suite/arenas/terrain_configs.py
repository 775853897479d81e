"""The terrain arenas' configs: plain frozen dataclasses, checked on construction.

Imports no other arena module, so every one of them may import it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def check_positive(name: str, value: float) -> None:
    """Raise ValueError unless value > 0."""
    if not value > 0:
        raise ValueError(f"{name} must be > 0 (got {value!r})")


def check_drawn_heights(range_name: str, low_high: tuple[float, float], fixed_name: str,
                        fixed_m: float | None) -> None:
    """Raise ValueError unless low_high is (low, high) with 0 < low <= high and fixed_m, the
    height that replaces the draws when set, is None or > 0."""
    if len(low_high) != 2 or not 0 < low_high[0] <= low_high[1]:
        raise ValueError(f"{range_name} must be (low, high) with 0 < low <= high "
                         f"(got {low_high!r})")
    if fixed_m is not None:
        check_positive(fixed_name, fixed_m)


def _check_fields(config: object, positive: tuple[str, ...], counts: tuple[str, ...] = (),
                  non_negative: tuple[str, ...] = ("first_x_m",)) -> None:
    """Raise ValueError naming the first field of `config` that is not > 0 (`positive`),
    >= 1 (`counts`) or >= 0 (`non_negative`)."""
    for name in positive:
        check_positive(name, getattr(config, name))
    for bound, names in ((1, counts), (0, non_negative)):
        for name in names:
            if getattr(config, name) < bound:
                raise ValueError(f"{name} must be >= {bound} (got {getattr(config, name)})")


_CELL_COUNT_TOLERANCE = 1e-6
"""How far (in cells) length_m / cell_m and width_m / cell_m may be from whole numbers."""


@dataclass(frozen=True)
class PlatformsConfig:
    """Raised platforms (paper's training terrain; defaults from the paper's code).
    Platform i spans x in [first_x_m + i spacing_m, ... + length_m) and rises rises_m[i]."""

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
        _check_fields(self, positive=("length_m", "width_m", "friction"))
        if not self.spacing_m > self.length_m:
            raise ValueError(f"spacing_m must be > length_m = {self.length_m} "
                             f"(got {self.spacing_m})")


@dataclass(frozen=True)
class HurdlesConfig:
    """Hurdles (paper, "Terrain Descriptions"): bars run_m deep every spacing_m.
    Each U(height_range_m) high per hurdle and episode; height_m, when set, fixes them all."""

    height_range_m: tuple[float, float] = (0.03, 0.06)
    height_m: float | None = None
    run_m: float = 0.06
    spacing_m: float = 2.0
    n_hurdles: int = 8
    first_x_m: float = 1.5
    width_m: float = 20.0
    friction: float = 0.5

    def __post_init__(self) -> None:
        check_drawn_heights("height_range_m", self.height_range_m, "height_m", self.height_m)
        _check_fields(self, positive=("run_m", "width_m", "friction"), counts=("n_hurdles",))
        if not self.spacing_m > self.run_m:
            raise ValueError(f"spacing_m must be > run_m = {self.run_m} (got {self.spacing_m})")


@dataclass(frozen=True)
class StairsConfig:
    """Up-and-down staircases (paper, "Terrain Descriptions"): n_steps up, a landing, down.
    Each flight's rise is U(rise_range_m) per episode; rise_m, when set, fixes them all."""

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
        check_drawn_heights("rise_range_m", self.rise_range_m, "rise_m", self.rise_m)
        _check_fields(self, positive=("run_m", "landing_m", "width_m", "friction"),
                      counts=("n_steps", "n_flights"), non_negative=("gap_m", "first_x_m"))

    @property
    def flight_length_m(self) -> float:
        """Length (m) of one flight along x, from its first riser to its last."""
        return 2 * (self.n_steps - 1) * self.run_m + self.landing_m

    @property
    def rises_per_box(self) -> np.ndarray:
        """Top of each box of one flight, in rises: 1, ..., n, ..., 1."""
        up = np.arange(1, self.n_steps + 1)
        return np.concatenate([up, up[-2::-1]]).astype(float)


@dataclass(frozen=True)
class HeightfieldConfig:
    """Random cell terrain (paper, "Terrain Descriptions"): cells U(0, max_height_m) high.
    elevation_m is the hfield's compile-time vertical scale: the largest max_height_m allowed."""

    max_height_m: float = 0.05
    cell_m: float = 0.1
    samples_per_cell: int = 2
    first_x_m: float = 1.5
    length_m: float = 6.0
    width_m: float = 4.0
    elevation_m: float = 0.1
    friction: float = 0.5

    def __post_init__(self) -> None:
        _check_fields(self, positive=("cell_m", "length_m", "width_m", "elevation_m", "friction"),
                      counts=("samples_per_cell",))
        if not 0 <= self.max_height_m <= self.elevation_m:
            raise ValueError(f"max_height_m must be in [0, elevation_m = {self.elevation_m}] "
                             f"(got {self.max_height_m})")
        for name in ("length_m", "width_m"):
            cells = getattr(self, name) / self.cell_m
            if round(cells) < 1 or abs(cells - round(cells)) > _CELL_COUNT_TOLERANCE:
                raise ValueError(f"{name} must be a whole number >= 1 of cell_m = {self.cell_m}"
                                 f" (got {getattr(self, name)})")
        if self.samples_per_cell * round(self.width_m / self.cell_m) < 2:
            raise ValueError("width_m must hold at least 2 samples (raise samples_per_cell)")

    @property
    def cells_xy(self) -> tuple[int, int]:
        """Number of cells along x and along y."""
        return round(self.length_m / self.cell_m), round(self.width_m / self.cell_m)

    @property
    def sample_spacing_m(self) -> float:
        return self.cell_m / self.samples_per_cell
