"""The paper's 12 x 16 ray heightmap, cast once per control step with one `mj_multiRay` call."""

from __future__ import annotations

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
    """Casts the ray grid for one MuJoCo model; sees only terrain geoms (group 0)."""

    def __init__(self, config: RayGridConfig = RayGridConfig()) -> None:
        self.config = config
        points = grid_points_local(config)
        self._dirs_local = np.column_stack(
            [
                points[:, 0] - config.head_offset_m,
                points[:, 1],
                np.full(config.num_rays, -config.aim_depth_m),
            ]
        )
        self._dirs_local /= np.linalg.norm(self._dirs_local, axis=1, keepdims=True)
        self._geomgroup = np.zeros(mujoco.mjNGROUP, np.uint8)
        self._geomgroup[TERRAIN_GEOM_GROUP] = 1
        self._dirs_world = np.empty((config.num_rays, 3))
        self._geom_id = np.empty(config.num_rays, np.int32)
        self._dist = np.empty(config.num_rays)
        self._origin = np.empty(3)
        # Longest ray that can still read max_range_m vertically; farther geoms are skipped.
        self._cutoff_m = config.max_range_m / float(np.min(-self._dirs_local[:, 2]))

    def scan(
        self, model: mujoco.MjModel, data: mujoco.MjData, base_pos: np.ndarray, yaw_rad: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Returns (heights_m (num_rays,), hit_points_world (num_rays, 3)).

        Rays that miss report ``max_range_m`` and a hit point at that depth below the head;
        ``last_geom_ids`` keeps the geom each ray hit (-1: none), for plots and debugging.
        """
        cfg = self.config
        cos_yaw, sin_yaw = np.cos(yaw_rad), np.sin(yaw_rad)
        dl = self._dirs_local
        dw = self._dirs_world
        dw[:, 0] = cos_yaw * dl[:, 0] - sin_yaw * dl[:, 1]
        dw[:, 1] = sin_yaw * dl[:, 0] + cos_yaw * dl[:, 1]
        dw[:, 2] = dl[:, 2]
        origin = self._origin
        origin[0] = base_pos[0] + cos_yaw * cfg.head_offset_m
        origin[1] = base_pos[1] + sin_yaw * cfg.head_offset_m
        origin[2] = base_pos[2]
        mujoco.mj_multiRay(
            model, data, origin, dw.ravel(), self._geomgroup, 1, -1,
            self._geom_id, self._dist, None, cfg.num_rays, self._cutoff_m,
        )
        self.last_geom_ids = self._geom_id.copy()
        missed = self._geom_id < 0
        dist = np.where(missed, cfg.max_range_m / -dw[:, 2], self._dist)
        hits = origin + dist[:, None] * dw
        heights = np.clip(origin[2] - hits[:, 2], cfg.min_range_m, cfg.max_range_m)
        return heights, hits
