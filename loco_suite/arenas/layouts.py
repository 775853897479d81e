"""Pure layouts of the terrain arenas: no MJCF, no physics.

Box courses (``BoxLayout``), heightfield grids (``HeightfieldGrid``) and their ground heights,
from a config and a random state; ``terrain_kinds.KINDS`` says which serves which terrain.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)

HFIELD_BASE_DEPTH_M = 0.05
"""Depth of a heightfield's solid base below the ground plane (never reached by feet)."""


@dataclass(frozen=True, eq=False)
class BoxLayout:
    """Where the boxes of a box course stand; fixed by the config (heights are drawn apart).
    intervals_x_m: the course's obstacle intervals (one per box, or one per stairs flight)."""

    x_start_m: np.ndarray
    x_end_m: np.ndarray
    width_m: float
    friction: float
    intervals_x_m: tuple[tuple[float, float], ...]

    @property
    def n_boxes(self) -> int:
        return len(self.x_start_m)

    @property
    def course_end_x_m(self) -> float:
        return max(end for _, end in self.intervals_x_m)

    def box_size_pos(self, tops_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """MuJoCo half sizes and centres, shape (n_boxes, 3), of boxes with these tops."""
        tops_m = np.asarray(tops_m, dtype=float)
        size = np.stack([0.5 * (self.x_end_m - self.x_start_m),
                         np.full(self.n_boxes, 0.5 * self.width_m), 0.5 * tops_m], axis=1)
        pos = np.stack([0.5 * (self.x_start_m + self.x_end_m), np.zeros(self.n_boxes),
                        0.5 * tops_m], axis=1)
        return size, pos


def box_row(config: PlatformsConfig | HurdlesConfig, n_boxes: int, depth_m: float) -> BoxLayout:
    """n_boxes boxes depth_m deep, ``spacing_m`` apart from ``first_x_m``; one interval each
    (platforms: one ``length_m`` deep per rise; hurdles: n_hurdles bars ``run_m`` deep)."""
    starts = config.first_x_m + config.spacing_m * np.arange(n_boxes)
    ends = starts + depth_m
    intervals = tuple((float(a), float(b)) for a, b in zip(starts, ends, strict=True))
    return BoxLayout(starts, ends, config.width_m, config.friction, intervals)


def fixed_or_drawn_m(fixed_m: float | None, range_m: tuple[float, float], n: int,
                     random_state: np.random.RandomState) -> np.ndarray:
    """n heights (m): all fixed_m when set, else n U(range_m) draws (hurdles, stairs)."""
    if fixed_m is not None:
        return np.full(n, fixed_m)
    return random_state.uniform(*range_m, size=n)


def stairs_layout(config: StairsConfig) -> BoxLayout:
    """One box per tread and landing, flight after flight; one interval per flight."""
    box_lengths = np.full(2 * config.n_steps - 1, config.run_m)
    box_lengths[config.n_steps - 1] = config.landing_m
    offsets = np.concatenate([[0.0], np.cumsum(box_lengths)])
    flight_starts = config.first_x_m + (config.flight_length_m + config.gap_m) * np.arange(
        config.n_flights)
    starts = (flight_starts[:, None] + offsets[None, :-1]).ravel()
    ends = (flight_starts[:, None] + offsets[None, 1:]).ravel()
    length = config.flight_length_m
    intervals = tuple((float(x), float(x + length)) for x in flight_starts)
    return BoxLayout(starts, ends, config.width_m, config.friction, intervals)


def stairs_tops_m(config: StairsConfig, random_state: np.random.RandomState) -> np.ndarray:
    """Box tops of all flights: each flight's rise (rise_m, else U(rise_range_m)) times
    1, ..., n_steps, ..., 1."""
    rises = fixed_or_drawn_m(config.rise_m, config.rise_range_m, config.n_flights, random_state)
    return (rises[:, None] * config.rises_per_box[None, :]).ravel()


def stairs_flight_rises_m(config: StairsConfig, tops_m: np.ndarray) -> np.ndarray:
    """Rise (m) of each flight, from the box tops of :func:`stairs_tops_m`."""
    n_boxes = 2 * config.n_steps - 1
    return np.asarray(tops_m)[config.n_steps - 1::n_boxes] / config.n_steps


NO_BOXES = BoxLayout(np.zeros(0), np.zeros(0), 0.0, 0.0, ())
"""The layout of flat ground: a box course without boxes."""


def _as_points(x_m, y_m) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """x and y broadcast together as one row (1, P) each, and their common shape."""
    x_m, y_m = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
    return x_m.reshape(1, -1), y_m.reshape(1, -1), x_m.shape


def box_course_height(layout: BoxLayout, tops_m: np.ndarray, x_m, y_m) -> np.ndarray:
    """Ground height (m) of a box course at world points (x, y); broadcasts its inputs."""
    x, y, shape = _as_points(x_m, y_m)
    return box_courses_height(layout.x_start_m[None], layout.x_end_m[None],
                              np.asarray(tops_m, dtype=float)[None],
                              np.array([0.5 * layout.width_m]), x, y).reshape(shape)


def box_courses_height(x_start_m: np.ndarray, x_end_m: np.ndarray, tops_m: np.ndarray,
                       half_width_m: np.ndarray, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Ground heights (m) of n box courses at once: boxes (n, B >= 1) sorted along x (padding:
    x_start inf), half widths (n,), points (n, P); heights (n, P)."""
    index = np.sum(x_start_m[:, None, :] <= x_m[:, :, None], axis=-1) - 1  # searchsorted right
    clipped = np.maximum(index, 0)
    on_box = ((index >= 0) & (x_m < np.take_along_axis(x_end_m, clipped, axis=1))
              & (np.abs(y_m) <= half_width_m[:, None]))
    return np.where(on_box, np.take_along_axis(tops_m, clipped, axis=1), 0.0)


@dataclass(frozen=True, eq=False)
class HeightfieldGrid:
    """Sample grid of a heightfield patch: nrow rows along y, ncol columns along x, spacing_m
    apart, sample (0, 0) at origin_xy_m; fixed by the config."""

    nrow: int
    ncol: int
    spacing_m: float
    origin_xy_m: np.ndarray

    @property
    def half_size_xy_m(self) -> tuple[float, float]:
        """Half extents (m) of the patch: the MuJoCo hfield's size[0], size[1]."""
        return 0.5 * (self.ncol - 1) * self.spacing_m, 0.5 * (self.nrow - 1) * self.spacing_m

    @property
    def centre_x_m(self) -> float:
        return float(self.origin_xy_m[0] + self.half_size_xy_m[0])

    @property
    def course_end_x_m(self) -> float:
        """World x (m) of the patch's far edge."""
        return float(self.origin_xy_m[0] + (self.ncol - 1) * self.spacing_m)

    @property
    def intervals_x_m(self) -> tuple[tuple[float, float], ...]:
        """The patch's x interval (m), as a course's obstacle intervals."""
        return ((float(self.origin_xy_m[0]), self.course_end_x_m),)


def heightfield_grid(config: HeightfieldConfig) -> HeightfieldGrid:
    """The sample grid of ``Heightfield``: samples_per_cell^2 samples per cell."""
    cells_x, cells_y = config.cells_xy
    ncol, nrow = cells_x * config.samples_per_cell, cells_y * config.samples_per_cell
    spacing = config.sample_spacing_m
    half_y = 0.5 * (nrow - 1) * spacing
    return HeightfieldGrid(nrow, ncol, spacing, np.array([config.first_x_m, -half_y]))


def heightfield_samples_m(config: HeightfieldConfig,
                          random_state: np.random.RandomState) -> np.ndarray:
    """Sample heights (nrow, ncol): one U(0, max_height_m) draw per cell, repeated per sample."""
    cells = random_state.uniform(0.0, config.max_height_m, size=config.cells_xy[::-1])
    per_cell = config.samples_per_cell
    return np.repeat(np.repeat(cells, per_cell, axis=0), per_cell, axis=1)


def heightfield_height(grid: HeightfieldGrid, samples_m: np.ndarray, x_m, y_m) -> np.ndarray:
    """Ground height (m): MuJoCo's triangulation of the samples on the patch, else 0."""
    x, y, shape = _as_points(x_m, y_m)
    return heightfields_height(grid.origin_xy_m[None], np.array([grid.spacing_m]),
                               np.asarray(samples_m)[None], np.zeros(1, int), x, y).reshape(shape)


def heightfields_height(origin_xy_m: np.ndarray, spacing_m: np.ndarray, samples_m: np.ndarray,
                        which: np.ndarray, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
    """Ground heights (m) of k heightfield patches at once (MuJoCo's triangulation, else 0):
    patch j has its sample (0, 0) at origin_xy_m[j] (k, 2), spacing_m[j] apart, samples
    samples_m[which[j]] (of an (n, nrow, ncol) stack); points (k, P); heights (k, P)."""
    nrow, ncol = samples_m.shape[1:]
    u = (x_m - origin_xy_m[:, 0:1]) / spacing_m[:, None]
    v = (y_m - origin_xy_m[:, 1:2]) / spacing_m[:, None]
    inside = (u >= 0) & (u <= ncol - 1) & (v >= 0) & (v <= nrow - 1)
    col = np.clip(np.floor(u).astype(int), 0, ncol - 2)
    row = np.clip(np.floor(v).astype(int), 0, nrow - 2)
    fu, fv = np.clip(u - col, 0.0, 1.0), np.clip(v - row, 0.0, 1.0)
    z, patch = samples_m, np.asarray(which)[:, None]
    z00, z10 = z[patch, row, col], z[patch, row, col + 1]
    z01, z11 = z[patch, row + 1, col], z[patch, row + 1, col + 1]
    lower_right = z00 + fu * (z10 - z00) + fv * (z11 - z10)
    upper_left = z00 + fv * (z01 - z00) + fu * (z11 - z01)
    return np.where(inside, np.where(fu >= fv, lower_right, upper_left), 0.0)
