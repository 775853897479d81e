"""The paper's 12 x 16 ray heightmap: the ray grid's geometry and MuJoCo's own cast of it.

`HeightmapScanner` holds one grid's fan of rays (directions in the yaw frame, the readings'
conversion) and casts it with one `mj_multiRay` call, MuJoCo's general ray test. The task's
observations cast through `walkers.batch_scan.BatchRayCaster` instead, for one env and a batch
alike: the same hits bit for bit, in C, and several times faster on box terrain; it falls back
to this scanner's `cast` for geoms it does not know.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP


@dataclass(frozen=True)
class RayGridConfig:
    """Ray grid geometry (paper Sec. III-C and its code).

    A fan of rays from one origin, the "head" (``head_offset_m`` ahead of the base, at base
    height), like a depth camera fixed in the yaw-aligned frame. Each ray aims at a grid
    point ``grid_center_m`` ahead of the base, ``aim_depth_m`` below the head (the nominal
    standing height, so on flat ground each ray hits its grid point). The reading is the
    vertical distance ``head_z - hit_z``, clipped to ``[min_range_m, max_range_m]`` like a
    commercial RGB-D camera; rays that hit nothing read ``max_range_m``.
    """

    num_x: int = 12
    num_y: int = 16
    spacing_m: float = 0.03
    grid_center_m: float = 0.37
    head_offset_m: float = 0.27
    aim_depth_m: float = 0.27
    min_range_m: float = 0.1
    max_range_m: float = 8.0

    @property
    def num_rays(self) -> int:
        return self.num_x * self.num_y


REAR_RAY_GRID = RayGridConfig(num_x=8, num_y=8, spacing_m=0.04, grid_center_m=-0.19,
                              head_offset_m=-0.19)
"""The optional rear heightmap (not in the paper; its Sec. VI names one as future work): 8 x 8
rays 4 cm apart under the rear feet, x from -0.33 to -0.05 m and y over +-0.14 m about the
base (the rear hips sit 0.19 m behind it), cast straight down from the rear hips' height.
4 cm rows never step over a 6 cm hurdle bar, which the front heightmap has left behind
when the rear feet reach it."""

BODY_RAY_GRID = RayGridConfig(num_x=14, num_y=8, spacing_m=0.04, grid_center_m=-0.07,
                              head_offset_m=-0.07)
"""The rear grid carried forward under the whole trunk (not in the paper): 14 x 8 rays 4 cm
apart, x from -0.33 to +0.19 m, so from the rear feet to where the front heightmap begins
(+0.205 m). `REAR_RAY_GRID` leaves -0.05 to +0.205 m unseen: a bar there, between the legs,
is in neither heightmap, and a front foot caught behind it stays caught (4 of 6 episodes on
10 cm hurdles ended so in docs/experiments/2026-12-21-body-grid.md's trace). Its first 8
columns lie on `REAR_RAY_GRID`'s points (`agents.widen` carries a policy over); cast from one
origin above the grid's centre."""

REAR_RAY_GRIDS: dict[str, RayGridConfig] = {"hips": REAR_RAY_GRID, "body": BODY_RAY_GRID}
"""`LocomotionConfig.rear_heightmap` names: True means "hips"."""


def rear_ray_grid(rear_heightmap: bool | str) -> RayGridConfig | None:
    """The grid `LocomotionConfig.rear_heightmap` selects (None for False; True is "hips")."""
    if rear_heightmap is False:
        return None
    if rear_heightmap is True:
        return REAR_RAY_GRID
    if isinstance(rear_heightmap, str) and rear_heightmap in REAR_RAY_GRIDS:
        return REAR_RAY_GRIDS[rear_heightmap]
    raise ValueError(f"rear_heightmap must be True, False or one of {tuple(REAR_RAY_GRIDS)}, "
                     f"got {rear_heightmap!r}")


def grid_points_local(config: RayGridConfig) -> np.ndarray:
    """Grid points (num_rays, 2) in the yaw frame relative to the base, y-major order.

    Index ``iy * num_x + ix`` (paper code); for the paper's grid x over +-0.165 m about
    ``grid_center_m`` and y over +-0.225 m.
    """
    half_x = 0.5 * config.spacing_m * (config.num_x - 1)
    half_y = 0.5 * config.spacing_m * (config.num_y - 1)
    xs = config.grid_center_m + np.linspace(-half_x, half_x, config.num_x)
    ys = np.linspace(-half_y, half_y, config.num_y)
    grid_x, grid_y = np.meshgrid(xs, ys)  # shape (num_y, num_x): y-major when flattened
    return np.stack([grid_x.ravel(), grid_y.ravel()], axis=-1)


class HeightmapScanner:
    """Casts the ray grid for one MuJoCo model; sees only terrain geoms (group 0).

    Per scan: a 2x2 rotation of the ray directions into the yaw frame, one `mj_multiRay`
    call, and the vertical distances; hit points are computed only when asked for.
    """

    def __init__(self, config: RayGridConfig = RayGridConfig()) -> None:
        self.config = config
        points = grid_points_local(config)
        dirs = np.column_stack([
            points[:, 0] - config.head_offset_m,
            points[:, 1],
            np.full(config.num_rays, -config.aim_depth_m),
        ])
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        self._dirs_local_xy = np.ascontiguousarray(dirs[:, :2])
        self._down = -dirs[:, 2]  # vertical distance per unit ray length (> 0)
        self._dirs_world = dirs.copy()  # z never changes with yaw
        self._rotated_xy = np.empty((config.num_rays, 2))
        self._rotation_t = np.empty((2, 2))
        self._geomgroup = np.zeros(mujoco.mjNGROUP, np.uint8)
        self._geomgroup[TERRAIN_GEOM_GROUP] = 1
        # xy travel per metre of descent (yaw frame): a ray to grid point p has slope
        # (p - head) / aim_depth, so the slopes of all rays fill the rectangle
        # [x_lo, x_hi] x [y_lo, y_hi], which bounds the fan's extent.
        slopes = self._dirs_local_xy / self._down[:, None]
        (x_lo, y_lo), (x_hi, y_hi) = slopes.min(axis=0), slopes.max(axis=0)
        self._slope_box = (float(x_lo), float(x_hi), float(y_lo), float(y_hi))
        self._geom_id = np.empty(config.num_rays, np.int32)
        self._dist = np.empty(config.num_rays)
        self._origin = np.empty(3)
        # Longest ray that can still read max_range_m vertically; farther geoms are skipped.
        self._cutoff_m = config.max_range_m / float(np.min(self._down))

    def scan(
        self, model: mujoco.MjModel, data: mujoco.MjData, base_pos: np.ndarray, yaw_rad: float
    ) -> np.ndarray:
        """Heights (num_rays,) in m: head height minus hit height, clipped to the range.

        Rays that miss read ``max_range_m``. `last_geom_ids` and `hit_points()` describe
        this scan, for plots and debugging.
        """
        self.cast(model, data, base_pos, yaw_rad, self._geom_id, self._dist)
        return self.heights(self._dist, self._geom_id)

    def heights(self, dist: np.ndarray, geom_id: np.ndarray) -> np.ndarray:
        """Readings (..., num_rays) in m from `cast`'s ray lengths and geom ids (any batch)."""
        cfg = self.config
        heights = dist * self._down
        heights[geom_id < 0] = cfg.max_range_m
        return np.clip(heights, cfg.min_range_m, cfg.max_range_m, out=heights)

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData, base_pos: np.ndarray,
             yaw_rad: float, geom_id: np.ndarray, dist: np.ndarray) -> None:
        """Casts the rays into `geom_id` (int32) and `dist` (float64), contiguous (num_rays,)
        each: the hit geom (-1: none) and the distance along each ray. `heights` converts.
        (`last_geom_ids` and `hit_points` describe `scan` calls only.)"""
        cfg = self.config
        cos_yaw, sin_yaw = math.cos(yaw_rad), math.sin(yaw_rad)
        rot_t = self._rotation_t
        rot_t[0, 0], rot_t[0, 1], rot_t[1, 0], rot_t[1, 1] = cos_yaw, sin_yaw, -sin_yaw, cos_yaw
        np.dot(self._dirs_local_xy, rot_t, out=self._rotated_xy)
        self._dirs_world[:, :2] = self._rotated_xy
        origin = self._origin
        origin[0] = base_pos[0] + cos_yaw * cfg.head_offset_m
        origin[1] = base_pos[1] + sin_yaw * cfg.head_offset_m
        origin[2] = base_pos[2]
        mujoco.mj_multiRay(model, data, origin, self._dirs_world.reshape(-1), self._geomgroup,
                           1, -1, geom_id, dist, None, cfg.num_rays, self._cutoff_m)

    @property
    def last_geom_ids(self) -> np.ndarray:
        """Geom hit by each ray of the last scan (-1: none)."""
        return self._geom_id.copy()

    def hit_points(self) -> np.ndarray:
        """World points (num_rays, 3) the last scan hit; misses at max_range_m below the head."""
        missed = self._geom_id < 0
        dist = np.where(missed, self.config.max_range_m / self._down, self._dist)
        return self._origin + dist[:, None] * self._dirs_world

