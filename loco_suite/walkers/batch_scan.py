"""One heightmap scan for a whole batch of sub-envs, the same numbers as each one's own.

A training worker scans every sub-env each control step. `HeightmapScanner.cast` makes one
`mj_multiRay` call per sub-env, and on stairs that call and its Python cost ~115 us of the
~700 us a sub-env's step takes. `BatchRayCaster` casts all sub-envs' fans at once: into planes
and boxes (flat, platforms, hurdles, stairs, the box curriculum, thrown cubes) with one call
of the compiled `_fan_rays.primitives`, and into each height field in reach with
`_fan_rays.hfields` (the distances of `mj_rayHfield`, ~1.7x faster than `mj_multiRay` on our
patch). Built without a C compiler, it casts planes and axis-aligned boxes with numpy
(`ray_casting`, the same arithmetic) and leaves height fields and rotated static boxes to the
scanner. A sub-env whose fan can reach another kind of static geom calls its scanner for that
step, and one with a moving geom other than a box always does. The hits, geoms and distances,
equal the scanner's bit for bit, including `mj_multiRay`'s own rules: which geoms it sees
(planes, height fields and the scan's group; no transparent geom) and the lowest geom id at
equal distances. (Its cutoff, the longest ray that can still read ``max_range_m``, ~13 m,
never drops the ground plane, and the fan's rays meet the ground within a metre, so no box is
ever cut off.)

The static terrain of sub-env i is read at `reset(i)`; call it after every episode reset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from loco_suite.simulation.data_rows import DataRows
from loco_suite.walkers.heightmap import CULL_MARGIN_M, HeightmapScanner, as_slice
from loco_suite.walkers.ray_casting import (
    box_distances,
    nearest,
    plane_distances,
    to_local_points,
    to_local_vectors,
)
from loco_suite.walkers.ray_scene import RayScene, field_args, world_aabb

try:
    from loco_suite.walkers import _fan_rays
except ImportError:  # built without a C compiler: numpy, and mj_multiRay for height fields
    _fan_rays = None

_KIND_PLANE, _KIND_BOX, _KIND_SKIP = 0, 1, -1
"""`_fan_rays.primitives`'s geom kinds (-1: a slot not tested this step)."""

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
        self._compiled = _fan_rays is not None
        self._scenes = [RayScene(model, cast_fields=self._compiled) for model in self._models]
        self._local_xy = first._dirs_local_xy
        self._dirs_z = first._dirs_world[:, 2].copy()
        self._slope_box = first._slope_box
        self._head_offset_m = first.config.head_offset_m
        num_planes = max(len(s.planes) for s in self._scenes)
        num_boxes = max(len(s.static_boxes) for s in self._scenes)
        # Without the extension, rotated static boxes go to the scanner with the others.
        num_others = max(len(s.others) + (0 if self._compiled else len(s.static_boxes))
                         for s in self._scenes)
        num_fields = max(len(s.fields) for s in self._scenes)
        self._plane_ids = np.full((n, num_planes), _NO_GEOM, np.int32)
        self._plane_pos = np.zeros((n, num_planes, 3))
        self._plane_mat = np.tile(_IDENTITY, (n, num_planes, 1))
        self._plane_size = np.zeros((n, num_planes, 3))
        self._box_ids = np.full((n, num_boxes), _NO_GEOM, np.int32)
        self._box_pos = np.zeros((n, num_boxes, 3))
        self._box_size = np.zeros((n, num_boxes, 3))
        # World bounding boxes of the static geoms the batch does not cast (without the
        # extension also height fields and rotated boxes): a sub-env whose fan can reach one
        # is scanned by its scanner that step.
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
        if self._compiled:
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
        self._num_moving = np.array([scene.moving.size for scene in self._scenes])
        self._moving_radius = [model.geom_rbound[scene.moving]
                               for scene, model in zip(self._scenes, self._models, strict=True)]
        # Each sub-env's moving geoms as a slice where contiguous (a thrown cube: one geom),
        # and views of its geom poses, read at every cast.
        self._moving_index = [as_slice(scene.moving) for scene in self._scenes]
        self._geom_xpos = [data.geom_xpos for data in self._datas]
        if self._compiled:
            self._cube_radius = np.zeros((n, num_moving, 1))
            # Every sub-env's moving geom poses in one read per cast (padded by geom 0: a
            # padding slot is skipped).
            moving = np.zeros((n, num_moving), np.intp)
            for i, scene in enumerate(self._scenes):
                moving[i, :scene.moving.size] = scene.moving
            self._moving_xpos = DataRows(self._geom_xpos,
                                         (3 * moving[..., None] + np.arange(3)).reshape(n, -1))
            self._moving_xmat = DataRows([data.geom_xmat for data in self._datas],
                                         (9 * moving[..., None] + np.arange(9)).reshape(n, -1))
        for index in range(n):
            self.reset(index)

    def reset(self, index: int) -> None:
        """Re-read sub-env `index`'s static terrain (after its episode reset)."""
        scene, model, data = self._scenes[index], self._models[index], self._datas[index]
        candidates = scene.static_boxes
        aligned = np.all(data.geom_xmat[candidates] == _IDENTITY, axis=1)
        boxes, others = candidates[aligned], np.concatenate([scene.others, candidates[~aligned]])
        if self._compiled:
            self._reset_slots(index)
            boxes, others = candidates, scene.others  # C casts rotated boxes too
        for ids, pos, size, rows in ((self._plane_ids, self._plane_pos, self._plane_size,
                                      scene.planes),
                                     (self._box_ids, self._box_pos, self._box_size, boxes)):
            k = rows.size
            ids[index, :k], ids[index, k:] = rows, _NO_GEOM
            pos[index, :k] = data.geom_xpos[rows]
            size[index, :k] = model.geom_size[rows]
        self._plane_mat[index, :scene.planes.size] = data.geom_xmat[scene.planes]
        self._planes_aligned = bool(np.all(self._plane_mat == _IDENTITY))
        for ids, low, high, valid in ((others, self._other_low, self._other_high,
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

    def cast(self, base_pos: np.ndarray, yaw_rad: np.ndarray, active: np.ndarray,
             geom_id: np.ndarray, dist: np.ndarray) -> None:
        """Casts the active sub-envs' fans into `geom_id` (n, R) and `dist` (n, R), as each
        scanner's `cast` would (-1 and -1 for a miss); inactive rows are left alone. Sub-envs
        whose fan can reach a geom numpy does not cast (a height field on its course, not
        parked away) call their scanner instead."""
        rows = np.flatnonzero(active & self._castable)
        # math.cos / math.sin as the scanner's cast, so the directions match it bit for bit.
        yaws = yaw_rad[rows].tolist()
        cos_yaw = np.array([math.cos(yaw) for yaw in yaws])
        sin_yaw = np.array([math.sin(yaw) for yaw in yaws])
        origin = np.empty((rows.size, 3))
        origin[:, 0] = base_pos[rows, 0] + cos_yaw * self._head_offset_m
        origin[:, 1] = base_pos[rows, 1] + sin_yaw * self._head_offset_m
        origin[:, 2] = base_pos[rows, 2]
        if self._other_valid.shape[1]:
            near_other = (self._reachable(origin, cos_yaw, sin_yaw, self._other_low[rows],
                                          self._other_high[rows])
                          & self._other_valid[rows]).any(axis=1)
            keep = ~near_other
            rows, origin, cos_yaw, sin_yaw = rows[keep], origin[keep], cos_yaw[keep], sin_yaw[keep]
        alone = np.ones(active.size, bool)
        alone[rows] = False
        for i in np.flatnonzero(active & alone):
            self._scanners[i].cast(self._models[i], self._datas[i], base_pos[i],
                                   float(yaw_rad[i]), geom_id[i], dist[i])
        if rows.size == 0:
            return
        rotation_t = np.empty((rows.size, 2, 2))
        rotation_t[:, 0, 0], rotation_t[:, 0, 1] = cos_yaw, sin_yaw
        rotation_t[:, 1, 0], rotation_t[:, 1, 1] = -sin_yaw, cos_yaw
        dirs = np.empty((rows.size, self._dirs_z.size, 3))
        dirs[..., :2] = np.matmul(self._local_xy, rotation_t)  # the scanner's np.dot, stacked
        dirs[..., 2] = self._dirs_z
        if self._compiled:
            best_geom, best = self._cast_compiled(rows, origin, dirs, cos_yaw, sin_yaw)
        else:
            best = np.full(dirs.shape[:2], np.inf)
            best_geom = np.full(dirs.shape[:2], _NO_GEOM, np.int32)
            self._cast_planes(rows, origin, dirs, best, best_geom)
            self._cast_boxes(rows, origin, dirs, cos_yaw, sin_yaw, best, best_geom)
            self._cast_moving(rows, origin, dirs, cos_yaw, sin_yaw, best, best_geom)
            missed = np.isinf(best)
            best[missed], best_geom[missed] = -1.0, -1
        if rows.size == dist.shape[0]:
            dist[:], geom_id[:] = best, best_geom
        else:
            dist[rows], geom_id[rows] = best, best_geom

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
        self._cube_radius[index, :scene.moving.size, 0] = self._moving_radius[index]

    def _cast_compiled(self, rows: np.ndarray, origin: np.ndarray, dirs: np.ndarray,
                       cos_yaw: np.ndarray, sin_yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(geom ids, distances) (m, R) of the fans of `rows` by `_fan_rays`: boxes out of a
        fan's reach (culled in C: static boxes and height fields by their bounding boxes,
        thrown cubes by their bounding spheres now) are skipped."""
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
        geom_id = np.empty(dirs.shape[:2], np.int32)
        dist = np.empty(dirs.shape[:2])
        yaw = np.column_stack([cos_yaw, sin_yaw])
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

    def _cast_planes(self, rows: np.ndarray, origin: np.ndarray, dirs: np.ndarray,
                     best: np.ndarray, best_geom: np.ndarray) -> None:
        pos, mat = self._plane_pos[rows], self._plane_mat[rows]
        local_origin = to_local_points(pos, mat, origin[:, None, :])
        # MuJoCo's map by an identity is exact: the directions stay as they are.
        local_dirs = dirs[:, None] if self._planes_aligned else to_local_vectors(mat, dirs[:, None])
        ids = self._plane_ids[rows]
        hits = plane_distances(local_origin, local_dirs, self._plane_size[rows])
        hits[ids == _NO_GEOM] = np.inf  # padding
        self._merge(hits, ids, best, best_geom)

    def _cast_boxes(self, rows: np.ndarray, origin: np.ndarray, dirs: np.ndarray,
                    cos_yaw: np.ndarray, sin_yaw: np.ndarray, best: np.ndarray,
                    best_geom: np.ndarray) -> None:
        """The static axis-aligned boxes some ray of each fan can reach (as the scanner's
        culling: the fan's xy extent over each box's height range)."""
        pos, size, ids = self._box_pos[rows], self._box_size[rows], self._box_ids[rows]
        if pos.shape[1] == 0:
            return
        reach = (ids != _NO_GEOM) & self._reachable(origin, cos_yaw, sin_yaw, pos - size,
                                                    pos + size)
        pair_row, pair_box = np.nonzero(reach)  # by sub-env, then geom id
        if pair_row.size == 0:
            return
        pos, size = pos[pair_row, pair_box], size[pair_row, pair_box]
        hits = box_distances(origin[pair_row] - pos, dirs[pair_row], size)
        starts = np.flatnonzero(np.diff(pair_row, prepend=-1))
        nearest_hit = np.minimum.reduceat(hits, starts, axis=0)
        segment = np.repeat(np.arange(starts.size), np.diff(np.append(starts, pair_row.size)))
        ids = ids[pair_row, pair_box]
        tied = np.where(hits == nearest_hit[segment], ids[:, None], _NO_GEOM)
        nearest_geom = np.minimum.reduceat(tied, starts, axis=0)  # lowest id at equal hits
        hit_rows = pair_row[starts]
        row_best, row_geom = best[hit_rows], best_geom[hit_rows]
        nearest(row_best, row_geom, nearest_hit, nearest_geom)
        best[hit_rows], best_geom[hit_rows] = row_best, row_geom

    def _reachable(self, origin: np.ndarray, cos_yaw: np.ndarray, sin_yaw: np.ndarray,
                   low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """(n, K): whether any ray of fan i can enter world box k (low, high (n, K, 3)): as the
        scanner's culling, the fan's xy extent over the depths of the box's height range."""
        low, high = low - CULL_MARGIN_M, high + CULL_MARGIN_M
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

    def _moving_in_reach(self, rows: np.ndarray, origin: np.ndarray, cos_yaw: np.ndarray,
                         sin_yaw: np.ndarray) -> list[tuple[int, np.ndarray]]:
        """(j, mask over the moving geoms of sub-env rows[j]) for each fan that can reach a
        moving box (a thrown cube): one reach test of their bounding spheres, read from each
        sub-env's data now, for the batch (a cube rests far away between throws); the numpy
        cast's culling (the compiled one culls in C)."""
        with_moving = np.flatnonzero(self._num_moving[rows] > 0)
        if with_moving.size == 0:
            return []
        centre = np.zeros((with_moving.size, self._num_moving.max(), 3))
        radius = np.zeros(centre.shape[:2])
        for k, j in enumerate(with_moving):
            ids = self._scenes[rows[j]].moving
            centre[k, :ids.size] = self._geom_xpos[rows[j]][self._moving_index[rows[j]]]
            radius[k, :ids.size] = self._moving_radius[rows[j]]
        reach = self._reachable(origin[with_moving], cos_yaw[with_moving], sin_yaw[with_moving],
                                centre - radius[..., None], centre + radius[..., None])
        reach &= np.arange(centre.shape[1]) < self._num_moving[rows[with_moving], None]  # padding
        return [(int(with_moving[k]), reach[k, :self._num_moving[rows[with_moving[k]]]])
                for k in np.flatnonzero(reach.any(axis=1))]

    def _cast_moving(self, rows: np.ndarray, origin: np.ndarray, dirs: np.ndarray,
                     cos_yaw: np.ndarray, sin_yaw: np.ndarray, best: np.ndarray,
                     best_geom: np.ndarray) -> None:
        """Boxes on moving bodies (thrown cubes) in reach, read from each sub-env's data now."""
        for j, moving in self._moving_in_reach(rows, origin, cos_yaw, sin_yaw):
            i = rows[j]
            ids = self._scenes[i].moving[moving]
            model, data = self._models[i], self._datas[i]
            pos, mat = data.geom_xpos[ids], data.geom_xmat[ids]
            hits = box_distances(to_local_points(pos, mat, origin[j]),
                                 to_local_vectors(mat, dirs[j]), model.geom_size[ids])
            self._merge(hits[None], ids[None], best[j:j + 1], best_geom[j:j + 1])

    @staticmethod
    def _merge(hits: np.ndarray, ids: np.ndarray, best: np.ndarray,
               best_geom: np.ndarray) -> None:
        """Folds hits (n, G, R) of geoms ids (n, G), in ascending id order, into the best."""
        if hits.shape[1] == 0:
            return
        if hits.shape[1] == 1:
            nearest(best, best_geom, hits[:, 0], np.broadcast_to(ids, best_geom.shape))
            return
        first = np.argmin(hits, axis=1)  # the lowest id among equal distances
        new = np.take_along_axis(hits, first[:, None], 1)[:, 0]
        new_geom = np.take_along_axis(ids, first, 1)
        nearest(best, best_geom, new, new_geom)
