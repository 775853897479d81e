"""What one sub-env's heightmap rays can hit, sorted by how the batch casts each kind.

`RayScene` splits the geoms `mj_multiRay` sees into planes, static and moving boxes, height
fields and the rest (left to each sub-env's scanner).
"""

from __future__ import annotations

import mujoco
import numpy as np

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP


def visible_geoms(model: mujoco.MjModel) -> np.ndarray:
    """Geoms the scan's `mj_multiRay` call can hit (its ``ray_eliminate``): planes and height
    fields always, other geoms in the terrain group; none that is fully transparent."""
    group = model.geom_group == TERRAIN_GEOM_GROUP
    always = np.isin(model.geom_type, (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD))
    matid = model.geom_matid
    alpha = np.where(matid >= 0, model.mat_rgba[np.maximum(matid, 0), 3], model.geom_rgba[:, 3])
    return np.flatnonzero((group | always) & (alpha != 0))


class RayScene:
    """What one sub-env's rays can hit, sorted into the kinds the batch treats apart."""

    def __init__(self, model: mujoco.MjModel) -> None:
        visible = visible_geoms(model)
        kinds = model.geom_type[visible]
        planes = kinds == mujoco.mjtGeom.mjGEOM_PLANE
        boxes = kinds == mujoco.mjtGeom.mjGEOM_BOX
        fields = kinds == mujoco.mjtGeom.mjGEOM_HFIELD
        static = model.body_weldid[model.geom_bodyid[visible]] == 0
        # A moving geom other than a box (or a moving plane) is never cast by the batch.
        self.castable = bool(np.all(static | boxes) and np.all(static[planes]))
        self.planes = visible[planes]
        self.static_boxes = visible[boxes & static]
        self.moving = visible[boxes & ~static]
        self.fields = visible[fields & static]
        self.others = visible[static & ~planes & ~boxes & ~fields]  # mj_multiRay's


def world_aabb(model: mujoco.MjModel, data: mujoco.MjData,
               ids: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World axis-aligned bounding boxes (low, high) (len(ids), 3) of the geoms `ids`."""
    rotation = data.geom_xmat[ids].reshape(-1, 3, 3)
    aabb = model.geom_aabb[ids]
    centre = data.geom_xpos[ids] + np.einsum("gij,gj->gi", rotation, aabb[:, :3])
    half = np.einsum("gij,gj->gi", np.abs(rotation), aabb[:, 3:])
    return centre - half, centre + half


def field_args(model: mujoco.MjModel, data: mujoco.MjData, geom: int
               ) -> tuple[np.ndarray, tuple[int, int, int], np.ndarray]:
    """The height field `geom` as `_fan_rays.hfields` takes it: its samples (a view of
    ``hfield_data``, so a new episode's heights are seen), (nrow, ncol, geom), and its size
    and pose (16,)."""
    field = int(model.geom_dataid[geom])
    nrow, ncol = int(model.hfield_nrow[field]), int(model.hfield_ncol[field])
    start = int(model.hfield_adr[field])
    samples = model.hfield_data[start:start + nrow * ncol]
    pose = np.concatenate([model.hfield_size[field], data.geom_xpos[geom], data.geom_xmat[geom]])
    return samples, (nrow, ncol, int(geom)), pose
