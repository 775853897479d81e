"""Ray distances to planes and boxes in MuJoCo's own arithmetic, batched with numpy.

`mj_multiRay` casts one fan of rays per call into one model, so a worker stepping many
sub-envs pays its per-call and per-ray overhead (two `atan2` per ray, a loop over every body
and geom) once per sub-env. These functions do the same intersections for whole batches of
fans at once. They repeat MuJoCo's operations in its order (``engine_ray.c``: the map into
the geom frame, one face of a box per axis, the plane's front-face test), so the distances
are bit for bit the ones `mj_multiRay` returns (tested against it, on the x86-64 wheels; a
MuJoCo build that fuses multiply-adds would differ in the last bit for rotated boxes). A miss
is ``inf``.
"""

from __future__ import annotations

import mujoco
import numpy as np

MIN_VAL = mujoco.mjMINVAL
"""MuJoCo's smallest denominator; an axis whose direction is within it has no face hit."""


def to_local_points(pos: np.ndarray, mat: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``mat' (points - pos)``: points (..., 3) in the frames (pos (..., 3), mat (..., 9))."""
    dif = points - pos
    return _rotate_transposed(mat, dif[..., 0], dif[..., 1], dif[..., 2])


def to_local_vectors(mat: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """``mat' vectors``: vectors (..., R, 3) in the frames mat (..., 9)."""
    m = mat[..., None, :]
    return _rotate_transposed(m, vectors[..., 0], vectors[..., 1], vectors[..., 2])


def _rotate_transposed(mat: np.ndarray, x: np.ndarray, y: np.ndarray,
                       z: np.ndarray) -> np.ndarray:
    """Row by row as MuJoCo's ``ray_map``: ``mat[0] x + mat[3] y + mat[6] z``, ..."""
    return np.stack([mat[..., 0] * x + mat[..., 3] * y + mat[..., 6] * z,
                     mat[..., 1] * x + mat[..., 4] * y + mat[..., 7] * z,
                     mat[..., 2] * x + mat[..., 5] * y + mat[..., 8] * z], axis=-1)


def plane_distances(origin: np.ndarray, dirs: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Distances (..., R) along dirs (..., R, 3) from origin (..., 3), both in the plane's
    frame, to its front face (``inf``: a miss, a ray parallel to or behind it, or a hit
    outside a finite plane's half-sizes size (..., 3) > 0)."""
    vz = dirs[..., 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        x = -origin[..., None, 2] / vz
    hit = (vz <= -MIN_VAL) & (x >= 0)
    for axis in (0, 1):
        half = size[..., None, axis]
        inside = np.abs(origin[..., None, axis] + x * dirs[..., axis]) <= half
        hit &= (half <= 0) | inside
    return np.where(hit, x, np.inf)


def box_distances(origin: np.ndarray, dirs: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Distances (..., R) along dirs (..., R, 3) from origin (..., 3), both in the box's
    frame, to the box of half-sizes size (..., 3) (``inf``: a miss).

    MuJoCo tests both faces of every axis and keeps the nearest hit at a distance >= 0. From
    outside a box the nearest is a face turned towards the ray, and from inside only a face
    turned away can be ahead, so one face per axis gives the same answer at half the cost.
    """
    inside = np.all(np.abs(origin) <= size, axis=-1)[..., None]
    best = np.inf
    with np.errstate(divide="ignore", invalid="ignore"):
        for axis, (a, b) in enumerate(((1, 2), (0, 2), (0, 1))):
            v = dirs[..., axis]
            half, start = size[..., None, axis], origin[..., None, axis]
            # MuJoCo's (side * size - lpnt) / lvec for the face ahead: entry, or exit if inside
            ahead = np.where((v > 0) == inside, half - start, -half - start)
            sol = ahead / v
            hit = sol >= 0
            if not np.all(np.abs(v) > MIN_VAL):
                hit &= np.abs(v) > MIN_VAL
            hit &= np.abs(origin[..., None, a] + sol * dirs[..., a]) <= size[..., None, a]
            hit &= np.abs(origin[..., None, b] + sol * dirs[..., b]) <= size[..., None, b]
            best = np.minimum(best, np.where(hit, sol, np.inf))
    return best


def nearest(dist: np.ndarray, geom: np.ndarray, new_dist: np.ndarray,
            new_geom: np.ndarray) -> None:
    """Keeps in (dist, geom) the nearer of each ray's two hits; at equal distances the lower
    geom id, as `mj_multiRay`'s loop over geoms in id order does. Updates in place."""
    better = (new_dist < dist) | ((new_dist == dist) & (new_geom < geom))
    np.copyto(dist, new_dist, where=better)
    np.copyto(geom, new_geom, where=better)
