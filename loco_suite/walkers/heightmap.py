"""The paper's 12 x 16 ray heightmap, cast once per control step with one `mj_multiRay` call."""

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


def grid_points_local(config: RayGridConfig) -> np.ndarray:
    """Grid points (num_rays, 2) in the yaw frame relative to the base, y-major order.

    Index ``iy * num_x + ix`` (paper code), x over +-0.165 m and y over +-0.225 m.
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
        self._geom_id = np.empty(config.num_rays, np.int32)
        self._dist = np.empty(config.num_rays)
        self._heights = np.empty(config.num_rays)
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
        mujoco.mj_multiRay(
            model, data, origin, self._dirs_world.reshape(-1), self._geomgroup, 1, -1,
            self._geom_id, self._dist, None, cfg.num_rays, self._cutoff_m,
        )
        heights = self._heights
        np.multiply(self._dist, self._down, out=heights)
        heights[self._geom_id < 0] = cfg.max_range_m
        np.clip(heights, cfg.min_range_m, cfg.max_range_m, out=heights)
        return heights.copy()

    @property
    def last_geom_ids(self) -> np.ndarray:
        """Geom hit by each ray of the last scan (-1: none)."""
        return self._geom_id.copy()

    def hit_points(self) -> np.ndarray:
        """World points (num_rays, 3) the last scan hit; misses at max_range_m below the head."""
        missed = self._geom_id < 0
        dist = np.where(missed, self.config.max_range_m / self._down, self._dist)
        return self._origin + dist[:, None] * self._dirs_world
