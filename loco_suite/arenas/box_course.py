"""The box-course machinery that platforms, hurdles and stairs share.

A box course is flat ground with full-width boxes standing on it, each box spanning one x
interval. The boxes are built once (a fixed count); every episode only their heights change,
written into the compiled model through ``physics.bind`` (no recompilation).

MuJoCo computes three collision bounds from a geom's size and pose at compile time and never
again: ``geom_rbound`` (bounding sphere), ``geom_aabb`` (local box) and the bounding-volume
hierarchy of the geom's body (``bvh_aabb``). The midphase walks that hierarchy whenever one of
two colliding bodies has several geoms: the world body (ground and every terrain geom) always
has, and so has the A1's calf (capsule and foot). With stale bounds a foot sinks through a box
that was raised after compilation, so :func:`refresh_box_bounds` recomputes all three.
"""

from __future__ import annotations

import abc

import mujoco
import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, LocoArena

OBSTACLE_MATERIAL = "obstacle"
"""Material of every obstacle (defined in base.xml: orange-brown, rgba 0.75 0.45 0.25 1)."""


def refresh_box_bounds(physics: mjcf.Physics, geom_ids: np.ndarray) -> None:
    """Recompute the collision bounds of box geoms whose size or pos was changed at runtime.

    Updates ``geom_rbound`` and ``geom_aabb`` of the boxes and the ``bvh_aabb`` nodes of their
    bodies' bounding-volume hierarchies (the tree topology stays that of the compiled model:
    still valid, only less tight after large moves).
    """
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


def _quat_to_mat(quat: np.ndarray) -> np.ndarray:
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def refresh_body_bvh(physics: mjcf.Physics, body_id: int) -> None:
    """Recompute a body's ``bvh_aabb`` nodes (body inertial frame) from its geoms' bounds."""
    model = physics.model
    adr, num = int(model.body_bvhadr[body_id]), int(model.body_bvhnum[body_id])
    if adr < 0:
        return
    inertial_rot = _quat_to_mat(model.body_iquat[body_id])
    inertial_pos = model.body_ipos[body_id]
    children = model.bvh_child[adr:adr + num]
    lower = np.empty((num, 3))
    upper = np.empty((num, 3))
    # Deepest nodes first, so that both children of a node are done before the node itself.
    for node in np.argsort(-model.bvh_depth[adr:adr + num], kind="stable"):
        kids = children[node][children[node] >= 0]
        if kids.size:
            lower[node] = lower[kids].min(axis=0)
            upper[node] = upper[kids].max(axis=0)
            continue
        geom = model.bvh_nodeid[adr + node]
        rot = inertial_rot.T @ _quat_to_mat(model.geom_quat[geom])
        centre = (inertial_rot.T @ (model.geom_pos[geom] - inertial_pos)
                  + rot @ model.geom_aabb[geom, :3])
        half = np.abs(rot) @ model.geom_aabb[geom, 3:]
        lower[node], upper[node] = centre - half, centre + half
    model.bvh_aabb[adr:adr + num, :3] = 0.5 * (lower + upper)
    model.bvh_aabb[adr:adr + num, 3:] = 0.5 * (upper - lower)


def as_random_state(seed: int | np.random.RandomState) -> np.random.RandomState:
    """A RandomState from a seed, or the given RandomState itself."""
    if isinstance(seed, np.random.RandomState):
        return seed
    return np.random.RandomState(seed)


def check_positive(name: str, value: float) -> None:
    """Raise ValueError unless value > 0."""
    if not value > 0:
        raise ValueError(f"{name} must be > 0 (got {value!r})")


def check_height_range(name: str, low_high: tuple[float, float]) -> None:
    """Raise ValueError unless low_high is (low, high) with 0 < low <= high."""
    if len(low_high) != 2 or not 0 < low_high[0] <= low_high[1]:
        raise ValueError(f"{name} must be (low, high) with 0 < low <= high (got {low_high!r})")


class BoxCourseArena(LocoArena, abc.ABC):
    """Flat ground plus boxes on fixed x intervals whose heights are redrawn every episode.

    Subclasses call :meth:`_build_boxes` once in their ``_build`` and implement
    :meth:`_draw_tops_m`. Box i spans x in [x_start_i, x_end_i), |y| <= width/2, z in
    [0, top_i]. Material "obstacle"; sliding friction from the config (MuJoCo uses the larger
    of two geoms' coefficients, so against the A1's 0.8 feet a lower value has no effect).
    """

    def _build_boxes(self, x_start_m: np.ndarray, x_end_m: np.ndarray, width_m: float,
                     friction: float, random_state: int | np.random.RandomState) -> None:
        self._x_start_m = np.asarray(x_start_m, dtype=float)
        self._x_end_m = np.asarray(x_end_m, dtype=float)
        self._half_width_m = 0.5 * width_m
        self._tops_m = self._draw_tops_m(as_random_state(random_state))
        self._pending = False
        self._boxes = []
        layout = zip(self._x_start_m, self._x_end_m, self._tops_m, strict=True)
        for i, (x0, x1, top) in enumerate(layout):
            self._boxes.append(self._mjcf_root.worldbody.add(
                "geom", name=f"box_{i}", type="box",
                size=(0.5 * (x1 - x0), self._half_width_m, 0.5 * top),
                pos=(0.5 * (x0 + x1), 0.0, 0.5 * top),
                material=OBSTACLE_MATERIAL, friction=(friction,),
                group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1,
            ))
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
        """Draw the next episode's terrain now (no simulator needed).

        ``terrain_height`` reflects it at once; the next :meth:`initialize_episode` writes it
        into the physics instead of drawing again. Tasks that place the walker from
        ``terrain_height`` call this first: composer runs the task's ``initialize_episode``
        before the arena's.
        """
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
        """World x intervals (m) of the obstacles: by default one per box."""
        return [(float(a), float(b)) for a, b in zip(self._x_start_m, self._x_end_m, strict=True)]

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        x_m, y_m = np.broadcast_arrays(np.asarray(x_m, dtype=float), np.asarray(y_m, dtype=float))
        index = np.searchsorted(self._x_start_m, x_m, side="right") - 1
        clipped = np.clip(index, 0, None)
        on_box = ((index >= 0) & (x_m < self._x_end_m[clipped])
                  & (np.abs(y_m) <= self._half_width_m))
        return np.where(on_box, self._tops_m[clipped], 0.0)
