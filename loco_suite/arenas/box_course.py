"""The box-course machinery that platforms, hurdles and stairs share.

Boxes are compiled once; each episode rewrites their heights in the model. MuJoCo computes
collision bounds only at compile time, and with stale ones a foot sinks through a raised box,
so :func:`refresh_box_bounds` recomputes them.
"""

from __future__ import annotations

import abc

import mujoco
import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, LocoArena
from loco_suite.arenas.layouts import BoxLayout, box_course_height

OBSTACLE_MATERIAL = "obstacle"
"""Material of every obstacle (defined in base.xml: orange-brown, rgba 0.75 0.45 0.25 1)."""


def refresh_box_bounds(physics: mjcf.Physics, geom_ids: np.ndarray) -> None:
    """Recompute ``geom_rbound``, ``geom_aabb`` and body ``bvh_aabb`` of moved box geoms.
    The tree topology stays the compiled one: still valid, only less tight after large moves."""
    model = physics.model
    geom_ids = np.asarray(geom_ids, dtype=int)
    if np.any(model.geom_type[geom_ids] != mujoco.mjtGeom.mjGEOM_BOX):
        raise ValueError("refresh_box_bounds handles box geoms only")
    sizes = model.geom_size[geom_ids]
    model.geom_rbound[geom_ids] = np.linalg.norm(sizes, axis=1)
    model.geom_aabb[geom_ids, :3] = 0.0
    model.geom_aabb[geom_ids, 3:] = sizes
    for body_id in np.unique(model.geom_bodyid[geom_ids]):
        refresh_body_bvh(physics, int(body_id))


def _quats_to_mats(quats: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of quaternions (n, 4): mju_quat2Mat's formula, vectorised."""
    q0, q1, q2, q3 = np.asarray(quats, dtype=float).T
    q00, q01, q02, q03 = q0 * q0, q0 * q1, q0 * q2, q0 * q3
    q11, q12, q13 = q1 * q1, q1 * q2, q1 * q3
    q22, q23, q33 = q2 * q2, q2 * q3, q3 * q3
    return np.stack([
        q00 + q11 - q22 - q33, 2 * (q12 - q03), 2 * (q13 + q02),
        2 * (q12 + q03), q00 - q11 + q22 - q33, 2 * (q23 - q01),
        2 * (q13 - q02), 2 * (q23 + q01), q00 - q11 - q22 + q33,
    ], axis=-1).reshape(-1, 3, 3)


def refresh_body_bvh(physics: mjcf.Physics, body_id: int) -> None:
    """Recompute a body's ``bvh_aabb`` nodes (body inertial frame) from its geoms' bounds."""
    model = physics.model
    adr, num = int(model.body_bvhadr[body_id]), int(model.body_bvhnum[body_id])
    if adr < 0:
        return
    nodes = slice(adr, adr + num)
    children = model.bvh_child[nodes]
    depth = model.bvh_depth[nodes]
    is_leaf = np.all(children < 0, axis=1)
    # Leaves: the geom's local box, rotated into the body's inertial frame.
    geoms = model.bvh_nodeid[nodes][is_leaf]
    inertial_rot = _quats_to_mats(model.body_iquat[body_id][None])[0]
    rot = inertial_rot.T @ _quats_to_mats(model.geom_quat[geoms])
    aabb = model.geom_aabb[geoms]
    centre = ((model.geom_pos[geoms] - model.body_ipos[body_id]) @ inertial_rot
              + (rot @ aabb[:, :3, None])[..., 0])
    half = (np.abs(rot) @ aabb[:, 3:, None])[..., 0]
    lower = np.empty((num, 3))
    upper = np.empty((num, 3))
    lower[is_leaf], upper[is_leaf] = centre - half, centre + half
    # Inner nodes: the union of their children's boxes (a missing child repeats the other).
    inner = np.flatnonzero(~is_leaf)
    kids = np.where(children[inner] >= 0, children[inner], children[inner][:, ::-1])
    for level in np.unique(depth[inner])[::-1]:
        at = depth[inner] == level
        node, (a, b) = inner[at], kids[at].T
        lower[node] = np.minimum(lower[a], lower[b])
        upper[node] = np.maximum(upper[a], upper[b])
    model.bvh_aabb[nodes, :3] = 0.5 * (lower + upper)
    model.bvh_aabb[nodes, 3:] = 0.5 * (upper - lower)


def as_random_state(seed: int | np.random.RandomState) -> np.random.RandomState:
    """A RandomState from a seed, or the given RandomState itself."""
    if isinstance(seed, np.random.RandomState):
        return seed
    return np.random.RandomState(seed)


class BoxCourseArena(LocoArena, abc.ABC):
    """Flat ground plus boxes on fixed x intervals whose heights are redrawn every episode.
    Subclasses call :meth:`_build_boxes` in ``_build`` and implement :meth:`_draw_tops_m`."""

    def _build_boxes(self, layout: BoxLayout,
                     random_state: int | np.random.RandomState) -> None:
        self._layout = layout
        self._tops_m = self._draw_tops_m(as_random_state(random_state))
        self._pending = False
        size, pos = layout.box_size_pos(self._tops_m)
        self._boxes = [
            self._mjcf_root.worldbody.add(
                "geom", name=f"box_{i}", type="box", size=size[i], pos=pos[i],
                material=OBSTACLE_MATERIAL, friction=(layout.friction,),
                group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1)
            for i in range(layout.n_boxes)]
        ground_x = self._ground_config.x_offset_m + self._ground_config.size_m[0]
        if self.course_end_x_m > ground_x:
            raise ValueError(f"course ends at x = {self.course_end_x_m:.2f} m, beyond the "
                             f"ground plane's edge at {ground_x:.2f} m")

    @abc.abstractmethod
    def _draw_tops_m(self, random_state: np.random.RandomState) -> np.ndarray:
        """Top heights (m) of all boxes for one episode, from the current config."""

    @property
    def boxes(self) -> list[mjcf.Element]:
        """The MJCF box geoms, ordered along x."""
        return list(self._boxes)

    @property
    def box_tops_m(self) -> np.ndarray:
        """Current top heights (m) of the boxes (those of the pending episode once prepared)."""
        return self._tops_m.copy()

    def prepare_episode(self, random_state: np.random.RandomState) -> None:
        """Draw the next episode's terrain now; :meth:`initialize_episode` then writes it.
        Composer initialises the task before the arena, so tasks placing the walker call this."""
        self._tops_m = self._draw_tops_m(random_state)
        self._pending = True

    def initialize_episode(self, physics: mjcf.Physics,
                           random_state: np.random.RandomState) -> None:
        """Composer hook: draw (unless prepared) and write this episode's box heights."""
        if not self._pending:
            self._tops_m = self._draw_tops_m(random_state)
        self._pending = False
        boxes = physics.bind(self._boxes)
        size, pos = np.array(boxes.size), np.array(boxes.pos)
        size[:, 2] = pos[:, 2] = 0.5 * self._tops_m
        boxes.size, boxes.pos = size, pos
        refresh_box_bounds(physics, boxes.element_id)

    def obstacle_intervals_x(self) -> list[tuple[float, float]]:
        """World x intervals (m) of the obstacles: one per box, or one per stairs flight."""
        return list(self._layout.intervals_x_m)

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        return box_course_height(self._layout, self._tops_m, x_m, y_m)

    def box_ground(self) -> tuple[BoxLayout, np.ndarray]:
        return self._layout, self._tops_m
