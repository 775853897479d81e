"""The paper's 12 x 16 ray heightmap cast by MuJoCo's own ray test.

The task's observations cast through the bit-identical, faster `batch_scan.BatchRayCaster`,
which falls back to this scanner's `cast` for geoms it does not know.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP
from loco_suite.walkers.ray_grid import RayFan, RayGridConfig


class HeightmapScanner(RayFan):
    """Casts the ray grid for one MuJoCo model with one `mj_multiRay`; sees terrain geoms only."""

    def __init__(self, config: RayGridConfig = RayGridConfig()) -> None:
        super().__init__(config)
        self._dirs_world = self.directions_local.copy()  # z never changes with yaw
        self._rotated_xy = np.empty((config.num_rays, 2))
        self._rotation_t = np.empty((2, 2))
        self._geomgroup = np.zeros(mujoco.mjNGROUP, np.uint8)
        self._geomgroup[TERRAIN_GEOM_GROUP] = 1
        self._geom_id = np.empty(config.num_rays, np.int32)
        self._dist = np.empty(config.num_rays)
        self._origin = np.empty(3)

    def scan(
        self, model: mujoco.MjModel, data: mujoco.MjData, base_pos: np.ndarray, yaw_rad: float
    ) -> np.ndarray:
        """Heights (num_rays,) in m: head height minus hit height, clipped; misses read max."""
        self.cast(model, data, base_pos, yaw_rad, self._geom_id, self._dist)
        return self.heights(self._dist, self._geom_id)

    def cast(self, model: mujoco.MjModel, data: mujoco.MjData, base_pos: np.ndarray,
             yaw_rad: float, geom_id: np.ndarray, dist: np.ndarray) -> None:
        """Casts the rays into `geom_id` (int32) and `dist` (float64), contiguous (num_rays,)
        each: the hit geom (-1: none) and the distance along each ray. `heights` converts.
        (`last_geom_ids` and `hit_points` describe `scan` calls only.)"""
        cfg = self.config
        cos_yaw, sin_yaw = math.cos(yaw_rad), math.sin(yaw_rad)
        rot_t = self._rotation_t
        rot_t[0, 0], rot_t[0, 1], rot_t[1, 0], rot_t[1, 1] = cos_yaw, sin_yaw, -sin_yaw, cos_yaw
        np.dot(self.dirs_local_xy, rot_t, out=self._rotated_xy)
        self._dirs_world[:, :2] = self._rotated_xy
        origin = self._origin
        origin[0] = base_pos[0] + cos_yaw * cfg.head_offset_m
        origin[1] = base_pos[1] + sin_yaw * cfg.head_offset_m
        origin[2] = base_pos[2]
        mujoco.mj_multiRay(model, data, origin, self._dirs_world.reshape(-1), self._geomgroup,
                           1, -1, geom_id, dist, None, cfg.num_rays, self.cutoff_m)

    @property
    def last_geom_ids(self) -> np.ndarray:
        """Geom hit by each ray of the last scan (-1: none)."""
        return self._geom_id.copy()

    def hit_points(self) -> np.ndarray:
        """World points (num_rays, 3) the last scan hit; misses at max_range_m below the head."""
        missed = self._geom_id < 0
        dist = np.where(missed, self.config.max_range_m / self.down, self._dist)
        return self._origin + dist[:, None] * self._dirs_world

