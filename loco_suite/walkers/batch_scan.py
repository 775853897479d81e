"""The heightmap cast of the task's observations: N worlds' fans at once (N >= 1), in C.

`BatchRayCaster` casts planes, boxes and height fields with `_fan_rays`, bit-identical to
`HeightmapScanner.cast` (`mj_multiRay`); other geoms fall back to the scanner. Call
`reset(i)` after every episode reset of sub-env i.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

from loco_suite.simulation.data_rows import DataRows
from loco_suite.walkers import _fan_rays
from loco_suite.walkers.heightmap import HeightmapScanner
from loco_suite.walkers.ray_scene import RayScene, field_args, world_aabb

_KIND_PLANE, _KIND_BOX, _KIND_SKIP = 0, 1, -1
"""`_fan_rays.primitives`'s geom kinds (-1: a slot not tested this step)."""

REACH_MARGIN_M = 1e-6
"""Slack added to every bounding box before culling, against round-off at tangent rays."""
_NO_GEOM = np.iinfo(np.int32).max
"""Geom id of "no hit yet": above every real id, so any hit at a finite distance wins."""
_IDENTITY = np.eye(3).ravel()


class BatchRayCaster:
    """Casts the fans of `scanners` (one per sub-env, same ray grid) into their own models."""

    def __init__(self, scanners: Sequence[HeightmapScanner], models: Sequence[mujoco.MjModel],
                 datas: Sequence[mujoco.MjData]) -> None:
        self._scanners, self._models, self._datas = list(scanners), list(models), list(datas)
        first = self._scanners[0]
        if any(s.config != first.config for s in self._scanners):
            raise ValueError("BatchRayCaster needs one ray grid for all sub-envs")
        n = len(self._scanners)
        self._scenes = [RayScene(model) for model in self._models]
        self._local_xy = np.ascontiguousarray(first.dirs_local_xy)
        self._dirs_z = first.directions_local[:, 2].copy()
        self._slope_box = first.slope_box
        self._head_offset_m = first.config.head_offset_m
        num_planes = max(len(s.planes) for s in self._scenes)
        num_boxes = max(len(s.static_boxes) for s in self._scenes)
        num_others = max(len(s.others) for s in self._scenes)
        num_fields = max(len(s.fields) for s in self._scenes)
        # World bounds of static geoms the batch does not cast (the scanner casts those).
        self._other_low = np.zeros((n, num_others, 3))
        self._other_high = np.zeros((n, num_others, 3))
        self._other_valid = np.zeros((n, num_others), bool)
        # Height fields' world bounding boxes, and the arguments of their compiled cast.
        self._field_low = np.zeros((n, num_fields, 3))
        self._field_high = np.zeros((n, num_fields, 3))
        self._field_valid = np.zeros((n, num_fields), bool)
        self._field_samples: list[list[np.ndarray]] = [[] for _ in range(n)]
        self._field_grid = np.zeros((n, num_fields, 3), np.int32)  # nrow, ncol, geom
        self._field_pose = np.zeros((n, num_fields, 16))  # hfield_size, xpos, xmat
        self._slopes = np.array(self._slope_box)
        # Every sub-env's planes, static boxes and moving boxes as slots for the C cast.
        num_moving = max(len(s.moving) for s in self._scenes)
        slots = num_planes + num_boxes + num_moving
        self._box_slots = slice(num_planes, num_planes + num_boxes)
        self._cube_slots = slice(num_planes + num_boxes, slots)
        self._slot_ids = np.full((n, slots), _NO_GEOM, np.int32)
        self._slot_kinds = np.full((n, slots), _KIND_SKIP, np.int32)
        self._slot_pos = np.zeros((n, slots, 3))
        self._slot_mat = np.tile(_IDENTITY, (n, slots, 1))
        self._slot_size = np.zeros((n, slots, 3))
        self._slot_low = np.zeros((n, slots, 3))
        self._slot_high = np.zeros((n, slots, 3))
        self._castable = np.array([scene.castable for scene in self._scenes])
        self._all_castable = bool(self._castable.all() and num_others == 0)
        self._every_row = np.arange(n)
        num_rays = first.config.num_rays
        self.readings_shape = (n, num_rays)
        """`readings`' shape: (sub-envs, rays)."""
        self._geom_id, self._dist = np.full((n, num_rays), -1, np.int32), np.zeros((n, num_rays))
        self._cube_radius = np.zeros((n, num_moving, 1))
        for i, (scene, model) in enumerate(zip(self._scenes, self._models, strict=True)):
            self._cube_radius[i, :scene.moving.size, 0] = model.geom_rbound[scene.moving]
        # Every sub-env's moving geom poses in one read per cast (padding: geom 0, skipped).
        moving = np.zeros((n, num_moving), np.intp)
        for i, scene in enumerate(self._scenes):
            moving[i, :scene.moving.size] = scene.moving
        self._moving_xpos = DataRows([data.geom_xpos for data in self._datas],
                                     (3 * moving[..., None] + np.arange(3)).reshape(n, -1))
        self._moving_xmat = DataRows([data.geom_xmat for data in self._datas],
                                     (9 * moving[..., None] + np.arange(9)).reshape(n, -1))
        for index in range(n):
            self.reset(index)

    def reset(self, index: int) -> None:
        """Re-read sub-env `index`'s static terrain (after its episode reset)."""
        scene, model, data = self._scenes[index], self._models[index], self._datas[index]
        self._reset_slots(index)
        for ids, low, high, valid in ((scene.others, self._other_low, self._other_high,
                                       self._other_valid),
                                      (scene.fields, self._field_low, self._field_high,
                                       self._field_valid)):
            k = ids.size
            low[index, :k], high[index, :k] = world_aabb(model, data, ids)
            valid[index] = np.arange(valid.shape[1]) < k
        self._field_samples[index] = []
        for k, geom in enumerate(scene.fields):
            samples, self._field_grid[index, k], self._field_pose[index, k] = field_args(
                model, data, geom)
            self._field_samples[index].append(samples)
        self._reset_field_pairs()

    def _reset_field_pairs(self) -> None:
        """Every sub-env's (fan, height field) pairs as `_fan_rays.hfields` takes them (the
        fields move only at resets; the C cast culls the pairs out of a fan's reach)."""
        num_fields = self._field_valid.shape[1]
        pairs = np.flatnonzero(self._field_valid.ravel())
        env, field = pairs // max(num_fields, 1), pairs % max(num_fields, 1)
        self._pair_fan = env.astype(np.int32)  # each pair's sub-env: its fan when all are cast
        self._pair_samples = [self._field_samples[i][k]
                              for i, k in zip(env.tolist(), field.tolist(), strict=True)]
        self._pair_grid = self._field_grid.reshape(-1, 3)[pairs]
        self._pair_pose = self._field_pose.reshape(-1, 16)[pairs]
        self._pair_bounds = np.concatenate([self._field_low.reshape(-1, 3)[pairs],
                                            self._field_high.reshape(-1, 3)[pairs]], axis=1)

    def readings(self, base_pos: np.ndarray, yaw_rad: np.ndarray,
                 active: np.ndarray) -> np.ndarray:
        """The fans' readings (n, R) m (`RayFan.heights`) for bases at `base_pos` (n, 3)
        facing `yaw_rad` (n,); rows not `active` read as misses."""
        geom_id, dist = self._geom_id, self._dist
        if not np.logical_and.reduce(active):
            geom_id[~active], dist[~active] = -1, 0.0
        self.cast(base_pos, yaw_rad, active, geom_id, dist)
        return self._scanners[0].heights(dist, geom_id)

    def cast(self, base_pos: np.ndarray, yaw_rad: np.ndarray, active: np.ndarray,
             geom_id: np.ndarray, dist: np.ndarray) -> None:
        """Casts the active sub-envs' fans into `geom_id` (n, R) and `dist` (n, R), as each
        scanner's `cast` would (-1 for a miss); inactive rows are left alone."""
        every = self._all_castable and bool(np.logical_and.reduce(active))
        rows = self._every_row if every else np.flatnonzero(active & self._castable)
        origin = np.empty((rows.size, 3))
        yaw = np.empty((rows.size, 2))  # cos, sin: libm's, as the scanner's cast
        dirs = np.empty((rows.size, self._dirs_z.size, 3))
        _fan_rays.fans(np.ascontiguousarray(base_pos if every else base_pos[rows]),
                       np.ascontiguousarray(yaw_rad if every else yaw_rad[rows]),
                       self._head_offset_m, self._local_xy, self._dirs_z, origin, yaw, dirs)
        if self._other_valid.shape[1]:
            near_other = (self._reachable(origin, yaw[:, 0], yaw[:, 1], self._other_low[rows],
                                          self._other_high[rows])
                          & self._other_valid[rows]).any(axis=1)
            keep = ~near_other
            rows, origin, yaw, dirs = rows[keep], origin[keep], yaw[keep], dirs[keep]
        if not every and rows.size < np.count_nonzero(active):
            alone = np.ones(active.size, bool)
            alone[rows] = False
            for i in np.flatnonzero(active & alone):
                self._scanners[i].cast(self._models[i], self._datas[i], base_pos[i],
                                       float(yaw_rad[i]), geom_id[i], dist[i])
        if rows.size == 0:
            return
        if rows.size == dist.shape[0]:
            self._cast_compiled(rows, origin, dirs, yaw, geom_id, dist)
        else:
            geom_id[rows], dist[rows] = self._cast_compiled(
                rows, origin, dirs, yaw, np.empty(dirs.shape[:2], np.int32),
                np.empty(dirs.shape[:2]))

    def _reset_slots(self, index: int) -> None:
        """Sub-env `index`'s slots for `_fan_rays.primitives`: planes, its static boxes (with
        their world bounding boxes) and its moving boxes (tested only when in reach)."""
        scene, model, data = self._scenes[index], self._models[index], self._datas[index]
        self._slot_kinds[index] = _KIND_SKIP
        self._slot_ids[index] = _NO_GEOM
        for ids, kind, start in ((scene.planes, _KIND_PLANE, 0),
                                 (scene.static_boxes, _KIND_BOX, self._box_slots.start)):
            part = slice(start, start + ids.size)
            self._slot_ids[index, part], self._slot_kinds[index, part] = ids, kind
            self._slot_pos[index, part] = data.geom_xpos[ids]
            self._slot_mat[index, part] = data.geom_xmat[ids]
            self._slot_size[index, part] = model.geom_size[ids]
            self._slot_low[index, part], self._slot_high[index, part] = world_aabb(model, data,
                                                                                  ids)
        cubes = slice(self._cube_slots.start, self._cube_slots.start + scene.moving.size)
        self._slot_ids[index, cubes], self._slot_kinds[index, cubes] = scene.moving, _KIND_BOX
        self._slot_size[index, cubes] = model.geom_size[scene.moving]

    def _cast_compiled(self, rows: np.ndarray, origin: np.ndarray, dirs: np.ndarray,
                       yaw: np.ndarray, geom_id: np.ndarray, dist: np.ndarray
                       ) -> tuple[np.ndarray, np.ndarray]:
        """(geom ids, distances) (m, R) of the fans of `rows` by `_fan_rays`, written into
        `geom_id` (int32) and `dist`: boxes out of a fan's reach (culled in C: static boxes
        and height fields by their bounding boxes, thrown cubes by their bounding spheres now)
        are skipped."""
        every = rows.size == self._slot_ids.shape[0]
        index = slice(None) if every else rows
        ids, pos, mat = self._slot_ids[index], self._slot_pos[index], self._slot_mat[index]
        size, low, high = self._slot_size[index], self._slot_low[index], self._slot_high[index]
        kinds = self._slot_kinds[index]
        cubes = self._cube_slots
        if cubes.stop > cubes.start:
            n, num_cubes = self._slot_ids.shape[0], cubes.stop - cubes.start
            pos[:, cubes] = self._moving_xpos.read().reshape(n, num_cubes, 3)[index]
            mat[:, cubes] = self._moving_xmat.read().reshape(n, num_cubes, 9)[index]
            radius = self._cube_radius[index]
            np.subtract(pos[:, cubes], radius, out=low[:, cubes])
            np.add(pos[:, cubes], radius, out=high[:, cubes])
        _fan_rays.primitives(origin, dirs, yaw, self._slopes, ids, kinds, pos, mat, size, low,
                             high, geom_id, dist)
        if self._pair_fan.size:
            if every:
                fans = self._pair_fan
            else:  # each pair's row in `rows` (-1: its sub-env is not cast)
                fan_of = np.full(self._slot_ids.shape[0], -1, np.int32)
                fan_of[rows] = np.arange(rows.size)
                fans = fan_of[self._pair_fan]
            _fan_rays.hfields(self._pair_samples, self._pair_grid, self._pair_pose, fans, origin,
                              dirs, geom_id, dist, yaw, self._slopes, self._pair_bounds)
        return geom_id, dist

    def _reachable(self, origin: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray,
                   low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """(n, K): whether any ray of fan i can enter world box k (low, high (n, K, 3)): as the
        fan's xy extent over the depths of the box's height range (the slopes of its rays fill
        a rectangle, see `HeightmapScanner`)."""
        low, high = low - REACH_MARGIN_M, high + REACH_MARGIN_M
        head_z = origin[:, 2:3]
        near, far = np.maximum(head_z - high[..., 2], 0.0), head_z - low[..., 2]
        sx_lo, sx_hi, sy_lo, sy_hi = self._slope_box
        c, s = cos_yaw[:, None], sin_yaw[:, None]
        x_lo = np.minimum(c * sx_lo, c * sx_hi) + np.minimum(-s * sy_lo, -s * sy_hi)
        x_hi = np.maximum(c * sx_lo, c * sx_hi) + np.maximum(-s * sy_lo, -s * sy_hi)
        y_lo = np.minimum(s * sx_lo, s * sx_hi) + np.minimum(c * sy_lo, c * sy_hi)
        y_hi = np.maximum(s * sx_lo, s * sx_hi) + np.maximum(c * sy_lo, c * sy_hi)
        ox, oy = origin[:, 0:1], origin[:, 1:2]
        return ((far >= 0.0)
                & (high[..., 0] >= ox + np.minimum(x_lo * near, x_lo * far))
                & (low[..., 0] <= ox + np.maximum(x_hi * near, x_hi * far))
                & (high[..., 1] >= oy + np.minimum(y_lo * near, y_lo * far))
                & (low[..., 1] <= oy + np.maximum(y_hi * near, y_hi * far)))


class HeightmapCasts:
    """A task's ray grids for N worlds (front; rear where it observes one), cast by one
    `BatchRayCaster` each, or read blind (every ray `blind_m`)."""

    def __init__(self, scanners: Sequence[HeightmapScanner],
                 rear_scanners: Sequence[HeightmapScanner] | None,
                 models: Sequence[mujoco.MjModel], datas: Sequence[mujoco.MjData],
                 blind_m: float | None = None) -> None:
        self._casters = {"heights": BatchRayCaster(scanners, models, datas), "rear_heights":
                         None if rear_scanners is None
                         else BatchRayCaster(rear_scanners, models, datas)}
        self._blind_m = blind_m

    def reset(self, index: int) -> None:
        """Re-read world `index`'s static terrain (after its reset)."""
        for caster in self._casters.values():
            if caster is not None:
                caster.reset(index)

    def __call__(self, base_pos: np.ndarray, yaw_rad: np.ndarray,
                 cast: np.ndarray) -> dict[str, np.ndarray | None]:
        """{"heights", "rear_heights"}: each grid's readings (n, rays) m, None for a grid not
        observed; rows not `cast` read as misses."""
        return {key: None if caster is None
                else np.full(caster.readings_shape, self._blind_m) if self._blind_m is not None
                else caster.readings(base_pos, yaw_rad, cast)
                for key, caster in self._casters.items()}
