"""The paper's 12 x 16 ray heightmap, cast once per control step with one `mj_multiRay` call.

`mj_multiRay` tests each ray against every geom whose angular bounds (seen from the head)
contain it; a wide geom, such as a 20 m stair step, contains every ray, so on stairs (27 boxes)
the scan cost ~4x what it does on flat ground. Before each call the scanner hides, for the
call's duration, the wide static terrain geoms no ray of the fan can reach (their world
bounding boxes against the fan's extent over their height range). Every ray also tests the
bounding sphere of every body with a bounding-volume hierarchy before looking at its geoms,
the A1's 13 included, although the scan's mask rejects all their geoms; for the call's
duration the scanner marks those bodies as having none (``body_bvhadr`` -1), so MuJoCo only
reads their geoms' rejection flags (~30 % of the scan on flat ground). Readings are identical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP

HIDDEN_GEOM_GROUP = (TERRAIN_GEOM_GROUP + 1) % mujoco.mjNGROUP
"""Group a culled geom sits in during one `mj_multiRay` call (outside the scan's mask)."""
CULL_MIN_GEOMS = 4
"""Fewest wide terrain geoms for which culling pays for itself (~4 us saved per geom)."""
CULL_MIN_WIDTH_M = 0.5
"""Geoms at least this wide in x or y (m) are culling candidates; the fan spans ~0.5 m."""
CULL_MARGIN_M = 1e-6
"""Slack added to every bounding box before culling, against round-off at tangent rays."""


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

    Per scan: a 2x2 rotation of the ray directions into the yaw frame, the culling of wide
    terrain geoms out of the fan's reach, one `mj_multiRay` call, and the vertical distances; hit
    points are computed only when asked for.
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
        self._cull_model: mujoco.MjModel | None = None
        self._cullable = np.empty(0, np.intp)
        self._cullable_index: np.ndarray | slice = self._cullable
        self._blind_bodies: np.ndarray | slice = np.empty(0, np.intp)
        self._blind_bvhadr = np.empty(0, np.int32)
        self._boxes_key: tuple[bytes, ...] | None = None
        self._wide = (np.empty(0, np.intp), np.empty((2, 0)), np.empty((2, 0)))
        self._wide_top_m = self._wide_bottom_m = 0.0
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
        if self._cull_model is not model:
            self._prepare(model)
        hidden = self._unreachable_geoms(model, data, origin, cos_yaw, sin_yaw)
        if hidden.size:
            model.geom_group[hidden] = HIDDEN_GEOM_GROUP
        blind = self._blind_bodies
        model.body_bvhadr[blind] = -1
        try:
            mujoco.mj_multiRay(
                model, data, origin, self._dirs_world.reshape(-1), self._geomgroup, 1, -1,
                geom_id, dist, None, cfg.num_rays, self._cutoff_m,
            )
        finally:
            model.body_bvhadr[blind] = self._blind_bvhadr
            if hidden.size:
                model.geom_group[hidden] = TERRAIN_GEOM_GROUP

    def _prepare(self, model: mujoco.MjModel) -> None:
        """Per-model constants (geom types, groups and bodies never change): the terrain geoms
        that culling may hide, and the bodies no ray can hit (none of their geoms is in the
        scan's mask, a plane or a height field) whose bounding volumes the scan skips."""
        terrain = np.flatnonzero(model.geom_group == TERRAIN_GEOM_GROUP)
        static = model.body_weldid[model.geom_bodyid[terrain]] == 0  # welded to the world
        not_plane = model.geom_type[terrain] != mujoco.mjtGeom.mjGEOM_PLANE
        self._cullable = terrain[static & not_plane]
        self._cullable_index = as_slice(self._cullable)
        visible_types = (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD)
        visible = (model.geom_group == TERRAIN_GEOM_GROUP) | np.isin(model.geom_type,
                                                                     visible_types)
        seen = np.unique(model.geom_bodyid[visible])
        blind = np.setdiff1d(np.flatnonzero(model.body_bvhadr >= 0), seen)
        self._blind_bodies = as_slice(blind)
        self._blind_bvhadr = model.body_bvhadr[self._blind_bodies].copy()
        self._cull_model, self._boxes_key = model, None

    def _unreachable_geoms(self, model: mujoco.MjModel, data: mujoco.MjData,
                           origin: np.ndarray, cos_yaw: float, sin_yaw: float) -> np.ndarray:
        """Wide static terrain geoms whose world bounding box no ray can enter.

        A ray descends from the head, so it meets geoms spanning z in [z_lo, z_hi] only at
        depths d in [max(0, head_z - max z_hi), head_z - min z_lo] below the head, where its
        xy is origin_xy + slope * d. The slopes (xy travel per metre of descent) fill the
        rectangle spanned by the corner rays, so the fan's xy range over those depths is four
        numbers; a box outside it in x or y cannot be hit. Only geoms wider than
        `CULL_MIN_WIDTH_M` are candidates: `mj_multiRay` already skips small geoms cheaply by
        their angular bounds, but tests wide ones (20 m stair steps) against every ray. Moving
        geoms (a thrown cube) are never hidden, so the cached boxes stay valid all episode.
        """
        if self._cull_model is not model:
            self._prepare(model)
        if self._cullable.size < CULL_MIN_GEOMS:
            return self._cullable[:0]
        ids, low, high = self._wide_boxes(model, data, self._cullable_index)
        if ids.size < CULL_MIN_GEOMS:
            return ids[:0]
        depth_near = max(origin[2] - self._wide_top_m, 0.0)
        depth_far = origin[2] - self._wide_bottom_m
        if depth_far < 0.0:  # every candidate lies above the head
            return ids
        # The fan's world (x, y) slopes: the slope box rotated by the yaw, as intervals.
        sx_lo, sx_hi, sy_lo, sy_hi = self._slope_box
        x_lo = min(cos_yaw * sx_lo, cos_yaw * sx_hi) + min(-sin_yaw * sy_lo, -sin_yaw * sy_hi)
        x_hi = max(cos_yaw * sx_lo, cos_yaw * sx_hi) + max(-sin_yaw * sy_lo, -sin_yaw * sy_hi)
        y_lo = min(sin_yaw * sx_lo, sin_yaw * sx_hi) + min(cos_yaw * sy_lo, cos_yaw * sy_hi)
        y_hi = max(sin_yaw * sx_lo, sin_yaw * sx_hi) + max(cos_yaw * sy_lo, cos_yaw * sy_hi)
        # ... over the depths: the reach (world, relative to the origin) of the whole fan.
        reach_lo = (origin[0] + min(x_lo * depth_near, x_lo * depth_far),
                    origin[1] + min(y_lo * depth_near, y_lo * depth_far))
        reach_hi = (origin[0] + max(x_hi * depth_near, x_hi * depth_far),
                    origin[1] + max(y_hi * depth_near, y_hi * depth_far))
        unreachable = ((high[0] < reach_lo[0]) | (low[0] > reach_hi[0])
                       | (high[1] < reach_lo[1]) | (low[1] > reach_hi[1]))
        return ids[unreachable]

    def _wide_boxes(self, model: mujoco.MjModel, data: mujoco.MjData, ids: np.ndarray | slice
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(ids, low, high): the geoms of `ids` wider than `CULL_MIN_WIDTH_M` in x or y, and
        the x and y bounds (2, n) of their world axis-aligned boxes plus a margin; recomputed
        only when the poses or local boxes of `ids` changed (static terrain changes only when
        an episode re-draws it). `ids` is a slice when the candidates are consecutive."""
        pos, mat, aabb = data.geom_xpos[ids], data.geom_xmat[ids], model.geom_aabb[ids]
        key = (pos.tobytes(), mat.tobytes(), aabb.tobytes())
        if key != self._boxes_key:
            rot = mat.reshape(-1, 3, 3)
            centre = pos + np.einsum("gij,gj->gi", rot, aabb[:, :3])
            half = np.einsum("gij,gj->gi", np.abs(rot), aabb[:, 3:]) + CULL_MARGIN_M
            wide = 2.0 * half[:, :2].max(axis=1) > CULL_MIN_WIDTH_M
            low, high = centre[wide] - half[wide], centre[wide] + half[wide]
            self._wide = (self._cullable[wide], low[:, :2].T.copy(), high[:, :2].T.copy())
            self._wide_top_m = float(high[:, 2].max()) if wide.any() else 0.0
            self._wide_bottom_m = float(low[:, 2].min()) if wide.any() else 0.0
            self._boxes_key = key
        return self._wide

    @property
    def last_geom_ids(self) -> np.ndarray:
        """Geom hit by each ray of the last scan (-1: none)."""
        return self._geom_id.copy()

    def hit_points(self) -> np.ndarray:
        """World points (num_rays, 3) the last scan hit; misses at max_range_m below the head."""
        missed = self._geom_id < 0
        dist = np.where(missed, self.config.max_range_m / self._down, self._dist)
        return self._origin + dist[:, None] * self._dirs_world


def as_slice(ids: np.ndarray) -> np.ndarray | slice:
    """`ids` (sorted) as a slice when they are consecutive (indexing by it makes views and
    assigns without a gather), else unchanged."""
    if ids.size and int(ids[-1]) - int(ids[0]) + 1 == ids.size:
        return slice(int(ids[0]), int(ids[-1]) + 1)
    return ids
