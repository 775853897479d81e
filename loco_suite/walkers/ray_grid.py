"""The heightmap's ray grids as geometry: where each ray points and what it reads, no simulator.

`HeightmapScanner` casts a `RayFan` into MuJoCo; `RayFan.elevation_readings` casts it into an
elevation map, so the deploy controller needs no MuJoCo.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from loco_suite.walkers import _fan_rays

ELEVATION_STEP_M = 0.01
"""Vertical march step (m) of `RayFan.elevation_readings`; hits are interpolated within it."""
ELEVATION_MAX_DROP_M = 1.5
"""How far below the head (m) `RayFan.elevation_readings` searches; deeper reads as a miss."""


@dataclass(frozen=True)
class RayGridConfig:
    """Ray grid geometry (paper Sec. III-C and its code): rays from a "head" at base height.

    Each ray aims ``aim_depth_m`` below the head at its grid point; the reading is
    ``head_z - hit_z`` clipped to ``[min_range_m, max_range_m]``; a miss reads ``max_range_m``.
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
"""Optional rear heightmap (paper Sec. VI future work): 8 x 8 rays, 4 cm, under the rear feet."""

BODY_RAY_GRID = RayGridConfig(num_x=14, num_y=8, spacing_m=0.04, grid_center_m=-0.07,
                              head_offset_m=-0.07)
"""`REAR_RAY_GRID` extended to the front heightmap (14 x 8, x -0.33..+0.19 m), no blind gap;
its first 8 columns lie on `REAR_RAY_GRID`'s points (`agents.widen` carries a policy over)."""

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


def _nearest_known(values: np.ndarray, known: np.ndarray, axis: int) -> np.ndarray:
    """`values` with unknown entries set to the nearest known one along `axis` (ties: lower)."""
    values, known = np.moveaxis(values, axis, -1), np.moveaxis(known, axis, -1)
    size = values.shape[-1]
    index = np.arange(size)
    below = np.maximum.accumulate(np.where(known, index, -size), axis=-1)
    above = np.minimum.accumulate(np.where(known, index, 2 * size)[..., ::-1], axis=-1)[..., ::-1]
    source = np.where(index - below <= above - index, below, above)
    filled = np.take_along_axis(values, np.clip(source, 0, size - 1), axis=-1)
    return np.moveaxis(np.where(known | (source < 0) | (source >= size), values, filled), -1, axis)


def fill_holes(readings: np.ndarray, holes: np.ndarray, config: RayGridConfig) -> np.ndarray:
    """Readings (..., num_rays) m with `holes` in-painted, as an elevation-mapping stack does.
    Nearest known reading across y first (keeps edges ahead), then along x; else `max_range_m`."""
    holes = np.asarray(holes, bool)
    if not holes.any():
        return readings
    shape = (*readings.shape[:-1], config.num_y, config.num_x)  # y-major: [..., iy, ix]
    known = ~holes.reshape(shape)
    values = np.asarray(readings, np.float64).reshape(shape)
    across_y = _nearest_known(values, known, axis=-2)
    column_known = np.broadcast_to(known.any(axis=-2, keepdims=True), shape)
    filled = _nearest_known(across_y, column_known, axis=-1)
    filled = np.where(column_known.any(axis=-1, keepdims=True), filled, config.max_range_m)
    return filled.reshape(readings.shape)


def grid_points_local(config: RayGridConfig) -> np.ndarray:
    """Grid points (num_rays, 2) in the yaw frame relative to the base, index iy * num_x + ix."""
    half_x = 0.5 * config.spacing_m * (config.num_x - 1)
    half_y = 0.5 * config.spacing_m * (config.num_y - 1)
    xs = config.grid_center_m + np.linspace(-half_x, half_x, config.num_x)
    ys = np.linspace(-half_y, half_y, config.num_y)
    grid_x, grid_y = np.meshgrid(xs, ys)  # shape (num_y, num_x): y-major when flattened
    return np.stack([grid_x.ravel(), grid_y.ravel()], axis=-1)


class RayFan:
    """One ray grid's fan: unit directions (yaw frame) from the head to each grid point."""

    def __init__(self, config: RayGridConfig = RayGridConfig()) -> None:
        self.config = config
        points = grid_points_local(config)
        dirs = np.column_stack([
            points[:, 0] - config.head_offset_m,
            points[:, 1],
            np.full(config.num_rays, -config.aim_depth_m),
        ])
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        self.directions_local = dirs
        """(num_rays, 3) unit directions in the yaw frame (z never changes with yaw)."""
        self.dirs_local_xy = np.ascontiguousarray(dirs[:, :2])
        self.down = -dirs[:, 2]
        """Vertical distance per unit ray length (> 0)."""
        # xy travel per metre of descent; their bounding box bounds the fan's extent.
        slopes = self.dirs_local_xy / self.down[:, None]
        (x_lo, y_lo), (x_hi, y_hi) = slopes.min(axis=0), slopes.max(axis=0)
        self.slope_box = (float(x_lo), float(x_hi), float(y_lo), float(y_hi))
        self.cutoff_m = config.max_range_m / float(np.min(self.down))
        """Longest ray that can still read max_range_m vertically; farther hits read it."""

    def heights(self, dist: np.ndarray, geom_id: np.ndarray) -> np.ndarray:
        """Readings (..., num_rays) in m from cast ray lengths and hit ids (< 0: a miss, which
        reads max_range_m), clipped to the range (one `_fan_rays.readings` call)."""
        dist = np.ascontiguousarray(dist, np.float64)
        out = np.empty(dist.shape)
        _fan_rays.readings(dist, np.ascontiguousarray(geom_id, np.int32), self.down,
                           self.config.min_range_m, self.config.max_range_m, out)
        return out

    def head_position(self, base_pos: np.ndarray, yaw_rad: float) -> np.ndarray:
        """The fan's origin (3,) m, world frame, for a base at `base_pos` facing `yaw_rad`."""
        offset, yaw = self.config.head_offset_m, float(yaw_rad)
        return np.array([base_pos[0] + math.cos(yaw) * offset,
                         base_pos[1] + math.sin(yaw) * offset, base_pos[2]])

    def elevation_readings(self, elevation: Callable[[np.ndarray], np.ndarray],
                           base_pos: np.ndarray, yaw_rad: float,
                           step_m: float = ELEVATION_STEP_M,
                           max_drop_m: float = ELEVATION_MAX_DROP_M) -> np.ndarray:
        """Readings (num_rays,) m of the fan marched down into `elevation` (world xy -> m).
        NaN marks an unseen cell; a ray meeting one before its hit is in-painted (`fill_holes`)."""
        head = self.head_position(base_pos, yaw_rad)
        c, s = math.cos(float(yaw_rad)), math.sin(float(yaw_rad))
        slope_world = self.dirs_local_xy / self.down[:, None] @ np.array([[c, s], [-s, c]])
        drops = np.arange(0.0, max_drop_m + step_m, step_m)  # (k,) descent below the head
        points = head[:2] + drops[:, None, None] * slope_world  # (k, rays, 2)
        gap = (head[2] - drops[:, None]) - np.asarray(elevation(points), np.float64)
        below = gap <= 0.0  # the ray is at or under the terrain (NaN: never)
        first = np.argmax(below, axis=0)
        rays = np.arange(below.shape[1])
        hit = below[first, rays]
        # unseen cells count from min_range_m down (nearer the head nothing reads anyway)
        unseen = np.isnan(gap) & (drops >= self.config.min_range_m)[:, None]
        first_unseen = np.where(unseen.any(axis=0), np.argmax(unseen, axis=0), drops.size)
        holes = np.where(hit, first_unseen < first, first_unseen < drops.size)
        before = np.maximum(first - 1, 0)
        g0, g1 = gap[before, rays], gap[first, rays]
        with np.errstate(invalid="ignore", divide="ignore"):
            fraction = np.where((first > 0) & (g0 > g1), g0 / (g0 - g1), 1.0)
        drop = drops[before] + np.nan_to_num(fraction) * (drops[first] - drops[before])
        dist = drop / self.down
        return fill_holes(self.heights(dist, np.where(hit, 0, -1)), holes, self.config)
