"""Shared test helpers: compile an arena alone and probe its terrain with MuJoCo rays."""

import mujoco
import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP


def compile_arena(arena):
    return mjcf.Physics.from_mjcf_model(arena.mjcf_model)


def ray_heights(physics, x_m, y_m, start_z_m=1.0):
    """Height of the first terrain geom straight below each point, by mj_ray."""
    groups = np.zeros(mujoco.mjNGROUP, dtype=np.uint8)
    groups[TERRAIN_GEOM_GROUP] = 1
    geom_id = np.zeros(1, dtype=np.int32)
    down = np.array([0.0, 0.0, -1.0])
    heights = []
    for x, y in zip(x_m, y_m, strict=True):
        dist = mujoco.mj_ray(physics.model.ptr, physics.data.ptr, np.array([x, y, start_z_m]),
                             down, groups, 1, -1, geom_id)
        heights.append(start_z_m - dist)
    return np.array(heights)
