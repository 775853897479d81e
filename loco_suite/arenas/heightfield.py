"""Heightfield: a patch of square cells, each raised by its own random height.

MuJoCo interpolates linearly between samples, so each cell gets 2 x 2 samples (as the
paper's PyBullet code): flat tops joined by ramps. ``terrain_height`` follows MuJoCo's triangles.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.box_course import OBSTACLE_MATERIAL
from loco_suite.arenas.layouts import (
    HFIELD_BASE_DEPTH_M,
    HeightfieldGrid,
    heightfield_grid,
    heightfield_height,
    heightfield_samples_m,
    upload_hfield_if_rendering,
)
from loco_suite.arenas.terrain_configs import HeightfieldConfig


class Heightfield(LocoArena):
    """A random-cell heightfield patch after a flat run-up; see :class:`HeightfieldConfig`.
    Keywords override config fields; cells are redrawn each episode into ``hfield_data``."""

    TERRAIN_NAME = "heightfield"

    def _build(self, config: HeightfieldConfig | None = None, *, name: str = "heightfield",
               ground: GroundConfig = GroundConfig(), **overrides) -> None:
        super()._build(name=name, ground=ground)
        self._config = cfg = dataclasses.replace(config or HeightfieldConfig(), **overrides)
        self._grid = grid = heightfield_grid(cfg)
        half_x, half_y = grid.half_size_xy_m
        self._hfield = self._mjcf_root.asset.add(
            "hfield", name="cells", nrow=grid.nrow, ncol=grid.ncol,
            size=(half_x, half_y, cfg.elevation_m, HFIELD_BASE_DEPTH_M))
        self._geom = self._mjcf_root.worldbody.add(
            "geom", name="heightfield", type="hfield", hfield=self._hfield,
            pos=(grid.centre_x_m, 0.0, 0.0), material=OBSTACLE_MATERIAL,
            friction=(cfg.friction,), group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1)
        ground_x = self._ground_config.x_offset_m + self._ground_config.size_m[0]
        if self.course_end_x_m > ground_x:
            raise ValueError(f"heightfield ends at x = {self.course_end_x_m:.2f} m, beyond the "
                             f"ground plane's edge at {ground_x:.2f} m")
        # The compiled hfield is flat; the first initialize_episode draws the first cells.
        self._samples_m = np.zeros((grid.nrow, grid.ncol))
        self._pending_samples_m: np.ndarray | None = None

    @property
    def config(self) -> HeightfieldConfig:
        return self._config

    @property
    def hfield(self) -> mjcf.Element:
        """The MJCF hfield asset (rows along y, columns along x)."""
        return self._hfield

    @property
    def geom(self) -> mjcf.Element:
        """The MJCF hfield geom (material "obstacle", terrain group, friction from config)."""
        return self._geom

    @property
    def sample_heights_m(self) -> np.ndarray:
        """Current sample heights (m), shape (nrow, ncol): row i at y, column j at x."""
        return self._samples_m.copy()

    @property
    def course_end_x_m(self) -> float:
        """World x (m) of the patch's far edge; flat ground beyond it."""
        return self._grid.end_x_m

    def obstacle_intervals_x(self) -> list[tuple[float, float]]:
        return [(float(self._grid.origin_xy_m[0]), self.course_end_x_m)]

    def set_difficulty(self, level_height_m: float) -> None:
        """Cells are U(0, level_height_m) from the next drawn episode on."""
        self._config = dataclasses.replace(self._config, max_height_m=level_height_m)

    def prepare_episode(self, random_state: np.random.RandomState) -> None:
        """Draw the next episode's cells now (see ``BoxCourseArena.prepare_episode``)."""
        self._samples_m = heightfield_samples_m(self._config, random_state)
        self._pending_samples_m = self._samples_m

    def initialize_episode(self, physics: mjcf.Physics,
                           random_state: np.random.RandomState) -> None:
        """Composer hook: draw (unless prepared) and write this episode's cells."""
        if self._pending_samples_m is None:
            self._pending_samples_m = heightfield_samples_m(self._config, random_state)
        self._samples_m, self._pending_samples_m = self._pending_samples_m, None
        hfield = physics.bind(self._hfield)
        start = int(hfield.adr)
        physics.model.hfield_data[start:start + self._samples_m.size] = (
            self._samples_m.ravel() / self._config.elevation_m)
        # Rendering keeps its own copy of the hfield.
        upload_hfield_if_rendering(physics, int(hfield.element_id))

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Ground height (m): MuJoCo's triangulation of the samples on the patch, else 0."""
        return heightfield_height(self._grid, self._samples_m, x_m, y_m)

    def heightfield_ground(self) -> tuple[HeightfieldGrid, np.ndarray]:
        return self._grid, self._samples_m
