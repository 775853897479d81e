"""`BatchTerrainHeights`: the clearance reward's ground heights for a batch of sub-envs at once.

Box courses and height fields are answered by one `layouts` call each, with the same numbers
as each arena's own `terrain_height`; any other ground asks its arena.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from loco_suite.arenas.base import LocoArena
from loco_suite.arenas.layouts import box_courses_height, heightfields_height


class BatchTerrainHeights:
    """Each sub-env's ground, reloaded from its arena after every episode reset (`load`)."""

    def __init__(self, arenas: Sequence[LocoArena]) -> None:
        self._arenas = list(arenas)
        n = len(self._arenas)
        self._on_boxes = np.zeros(n, bool)
        self._on_field = np.zeros(n, bool)
        self._field_origin = np.zeros((n, 2))
        self._field_spacing = np.ones(n)
        self._field_samples: np.ndarray | None = None
        # Boxes padded to the most any course has so far: padding starts at x = inf.
        self._box_start = np.full((n, 1), np.inf)
        self._box_end = np.zeros((n, 1))
        self._box_top = np.zeros((n, 1))
        self._box_half_width = np.zeros(n)

    def load(self, index: int) -> None:
        """Re-read sub-env `index`'s ground (its arena's current course)."""
        arena = self._arenas[index]
        self._load_boxes(index, arena.box_ground())
        self._load_field(index, arena.heightfield_ground())

    def _load_boxes(self, index: int, ground: tuple | None) -> None:
        """Row `index` of the padded box arrays (widened when a course has more boxes)."""
        self._on_boxes[index] = ground is not None
        if ground is None:
            return
        layout, tops = ground
        k = layout.n_boxes
        if k > self._box_start.shape[1]:
            extra = k - self._box_start.shape[1]
            n = len(self._arenas)
            self._box_start = np.hstack([self._box_start, np.full((n, extra), np.inf)])
            self._box_end = np.hstack([self._box_end, np.zeros((n, extra))])
            self._box_top = np.hstack([self._box_top, np.zeros((n, extra))])
        self._box_start[index, :k], self._box_start[index, k:] = layout.x_start_m, np.inf
        self._box_end[index, :k], self._box_top[index, :k] = layout.x_end_m, tops
        self._box_half_width[index] = 0.5 * layout.width_m

    def _load_field(self, index: int, ground: tuple | None) -> None:
        """Row `index` of the height-field arrays; a patch of another shape than the first
        one seen is left to its arena."""
        self._on_field[index] = False
        if ground is None:
            return
        grid, samples = ground
        if self._field_samples is None:
            self._field_samples = np.zeros((len(self._arenas), *samples.shape))
        if samples.shape != self._field_samples.shape[1:]:
            return
        self._on_field[index] = True
        self._field_origin[index], self._field_spacing[index] = grid.origin_xy_m, grid.spacing_m
        self._field_samples[index] = samples

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Ground heights (n, ...) m at world points (n, ..., 2) m of each sub-env's terrain,
        as its arena's `terrain_height`."""
        n = len(self._arenas)
        x, y = points[..., 0].reshape(n, -1), points[..., 1].reshape(n, -1)
        heights = box_courses_height(self._box_start, self._box_end, self._box_top,
                                     self._box_half_width, x, y)
        fields = np.flatnonzero(self._on_field)
        if fields.size:
            heights[fields] = heightfields_height(self._field_origin[fields],
                                                  self._field_spacing[fields],
                                                  self._field_samples, fields, x[fields],
                                                  y[fields])
        for i in np.flatnonzero(~self._on_boxes & ~self._on_field):
            heights[i] = self._arenas[i].terrain_height(x[i], y[i])
        return heights.reshape(points.shape[:-1])
