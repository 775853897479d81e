"""Heightfield: a patch of square cells, each raised by its own random height.

MuJoCo interpolates a heightfield linearly between its samples (two triangles per grid
square), so one sample per cell gives pyramid-like bumps rather than the paper's blocks. By
default each 0.1 m cell gets 2 x 2 samples of its height, 0.05 m apart, as in a public copy
of the paper's PyBullet code (after PyBullet's heightfield example; its samples are 0.07 m
apart, i.e. 0.14 m cells, where the paper says 0.1 m): a flat 0.05 m x 0.05 m top joined to
its neighbours by 0.05 m ramps.

Steeper ramps need more samples per cell and cost more: the collider tests every grid square
under a foot's bounding box and returns a contact per touching triangle. Measured here (A1,
open-loop trot, 1 ms steps, one thread, best of 7, us per physics step): flat 12.6, box
stairs 14.8, 1 sample per cell 18.0 (2.6 contacts), 2 samples 22.0 (4.3 contacts),
4 samples 29.4 (6.6 contacts). The heightfield is an evaluation terrain (training uses
platforms and stairs), so the default favours the paper's blocky look. ``terrain_height``
evaluates MuJoCo's own triangulation, so it matches what feet and rays hit.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.box_course import OBSTACLE_MATERIAL, check_positive
from loco_suite.arenas.layouts import (
    HFIELD_BASE_DEPTH_M,
    HeightfieldGrid,
    heightfield_grid,
    heightfield_height,
    heightfield_samples_m,
    upload_hfield_if_rendering,
)

_CELL_COUNT_TOLERANCE = 1e-6
"""How far (in cells) length_m / cell_m and width_m / cell_m may be from whole numbers."""


@dataclass(frozen=True)
class HeightfieldConfig:
    """Random cell terrain (paper, "Terrain Descriptions").

    Defaults: 0.1 m x 0.1 m cells, each U(0, max_height_m) = U(0, 0.05) m high (the paper's
    figures; it tests up to 0.08 m), on a length_m x width_m = 6 m x 4 m patch from
    first_x_m = 1.5 m; flat ground elsewhere. Samples sit on the patch's edges, so it spans
    one sample spacing less each way (x from 1.5 to 7.45 m, |y| <= 1.975 m), where the last
    cells' flat tops end.
    elevation_m is the MuJoCo hfield's vertical scale, fixed at compile time: the largest
    max_height_m that set_difficulty may ask for. friction 0.5 as the paper code's terrain.
    """

    max_height_m: float = 0.05
    cell_m: float = 0.1
    samples_per_cell: int = 2
    first_x_m: float = 1.5
    length_m: float = 6.0
    width_m: float = 4.0
    elevation_m: float = 0.1
    friction: float = 0.5

    def __post_init__(self) -> None:
        for name in ("cell_m", "length_m", "width_m", "elevation_m", "friction"):
            check_positive(name, getattr(self, name))
        if not 0 <= self.max_height_m <= self.elevation_m:
            raise ValueError(f"max_height_m must be in [0, elevation_m = {self.elevation_m}] "
                             f"(got {self.max_height_m})")
        if self.samples_per_cell < 1:
            raise ValueError(f"samples_per_cell must be >= 1 (got {self.samples_per_cell})")
        for name in ("length_m", "width_m"):
            cells = getattr(self, name) / self.cell_m
            if round(cells) < 1 or abs(cells - round(cells)) > _CELL_COUNT_TOLERANCE:
                raise ValueError(f"{name} must be a whole number >= 1 of cell_m = {self.cell_m}"
                                 f" (got {getattr(self, name)})")
        if self.samples_per_cell * round(self.width_m / self.cell_m) < 2:
            raise ValueError("width_m must hold at least 2 samples (raise samples_per_cell)")
        if self.first_x_m < 0:
            raise ValueError(f"first_x_m must be >= 0 (got {self.first_x_m})")

    @property
    def cells_xy(self) -> tuple[int, int]:
        """Number of cells along x and along y."""
        return round(self.length_m / self.cell_m), round(self.width_m / self.cell_m)

    @property
    def sample_spacing_m(self) -> float:
        return self.cell_m / self.samples_per_cell


class Heightfield(LocoArena):
    """A random-cell heightfield patch after a flat run-up; see :class:`HeightfieldConfig`.

    ``Heightfield(max_height_m=0.08)`` overrides config fields by keyword. Cell heights are
    redrawn every episode into ``physics.model.hfield_data`` (no recompilation).
    """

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
        # The compiled hfield is flat (MuJoCo zero-fills data that no file gives); the first
        # initialize_episode draws the first cells.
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
