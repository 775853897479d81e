"""The course machinery every terrain arena shares: boxes and one heightfield patch, compiled once.

Each episode draws one of the arena's terrains (:mod:`loco_suite.arenas.terrain_kinds`), rewrites
its boxes and cells in the model and parks the geoms it does not use at ``PARK_Y_M``. MuJoCo
computes collision bounds only at compile time, and with stale ones a foot sinks through a raised
box, so :func:`refresh_box_bounds` recomputes them.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping

import mujoco
import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, LocoArena
from loco_suite.arenas.layouts import (
    HFIELD_BASE_DEPTH_M,
    BoxLayout,
    HeightfieldGrid,
    box_course_height,
    heightfield_height,
)
from loco_suite.arenas.terrain_kinds import KINDS, TerrainConfig

OBSTACLE_MATERIAL = "obstacle"
"""Material of every obstacle (defined in base.xml: orange-brown, rgba 0.75 0.45 0.25 1)."""

PARK_Y_M = 500.0
"""World y (m) of parked geoms: far beyond the 30 m ground plane, feet, rays and throws."""

PARK_HALF_SIZE_M = 0.05
"""Half size (m) of a parked box (small bounds: nothing to test against)."""

_PARK_X_SPACING_M = 0.5
"""Parked boxes stand in index order along x, so the compiled BVH splits them as layouts do."""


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


class TerrainCourse(LocoArena, abc.ABC):
    """Flat ground plus the courses of one or more terrains in one compiled model, one terrain
    per episode. Subclasses call :meth:`_build_course` in ``_build`` and implement
    :meth:`_next_episode`."""

    def _build_course(self, configs: Mapping[str, TerrainConfig],
                      random_state: int | np.random.RandomState) -> None:
        """Lay out each terrain of `configs`; the first is drawn into the compiled model."""
        self._configs = dict(configs)
        self._shapes = {t: KINDS[t].layout(config) for t, config in self._configs.items()}
        ground_x = self._ground_config.x_offset_m + self._ground_config.size_m[0]
        for terrain, shape in self._shapes.items():
            if shape.course_end_x_m > ground_x:
                raise ValueError(f"{terrain} course ends at x = {shape.course_end_x_m:.2f} m, "
                                 f"beyond the ground plane's edge at {ground_x:.2f} m")
        self._layouts = {t: s for t, s in self._shapes.items() if isinstance(s, BoxLayout)}
        self._grid: HeightfieldGrid | None = self._shapes.get("heightfield")
        self._terrain = next(iter(self._configs))
        self._tops_m = np.zeros(0)
        self._samples_m = None if self._grid is None else np.zeros((self._grid.nrow,
                                                                     self._grid.ncol))
        if self._terrain in self._layouts:  # a seed, or a RandomState itself
            if not isinstance(random_state, np.random.RandomState):
                random_state = np.random.RandomState(random_state)
            self._tops_m = KINDS[self._terrain].draw_m(self._configs[self._terrain], random_state)
        self._pending = False

        n_boxes = max((layout.n_boxes for layout in self._layouts.values()), default=0)
        size, pos, friction = self._box_state(n_boxes)
        self._boxes = [
            self._mjcf_root.worldbody.add(
                "geom", name=f"box_{i}", type="box", size=size[i], pos=pos[i],
                material=OBSTACLE_MATERIAL, friction=(friction[i],),
                group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1)
            for i in range(n_boxes)]
        self._hfield = self._hfield_geom = None
        if self._grid is not None:
            cfg = self._configs["heightfield"]
            half_x, half_y = self._grid.half_size_xy_m
            self._hfield = self._mjcf_root.asset.add(
                "hfield", name="cells", nrow=self._grid.nrow, ncol=self._grid.ncol,
                size=(half_x, half_y, cfg.elevation_m, HFIELD_BASE_DEPTH_M))
            self._hfield_geom = self._mjcf_root.worldbody.add(
                "geom", name="heightfield", type="hfield", hfield=self._hfield,
                pos=self._hfield_pos(), material=OBSTACLE_MATERIAL, friction=(cfg.friction,),
                group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1)

    @abc.abstractmethod
    def _next_episode(self, random_state: np.random.RandomState) -> tuple[str, TerrainConfig]:
        """The next episode's terrain and config (may draw from random_state)."""

    @property
    def current_terrain(self) -> str:
        """The terrain of the current (or prepared) episode."""
        return self._terrain

    def prepare_episode(self, random_state: np.random.RandomState) -> None:
        """Draw the next episode's terrain now; :meth:`initialize_episode` then writes it.
        Composer initialises the task before the arena, so tasks placing the walker call this."""
        self._draw(random_state)
        self._pending = True

    def initialize_episode(self, physics: mjcf.Physics,
                           random_state: np.random.RandomState) -> None:
        """Composer hook: draw (unless prepared) and write this episode's terrain."""
        if not self._pending:
            self._draw(random_state)
        self._pending = False
        model = physics.model
        if self._boxes:
            ids = physics.bind(self._boxes).element_id
            size, pos, friction = self._box_state(len(self._boxes))
            model.geom_size[ids] = size
            model.geom_pos[ids] = pos
            model.geom_friction[ids, 0] = friction
        if self._hfield_geom is not None:
            model.geom_pos[physics.bind(self._hfield_geom).element_id] = self._hfield_pos()
            if self._terrain == "heightfield":
                hfield = physics.bind(self._hfield)
                start = int(hfield.adr)
                model.hfield_data[start:start + self._samples_m.size] = (
                    self._samples_m.ravel() / self._configs["heightfield"].elevation_m)
                # The renderer's copy, only if a rendering context exists already (asking
                # `physics.contexts` would create a GL context on headless training runs).
                contexts = getattr(physics, "_contexts", None)
                if contexts:
                    with contexts.gl.make_current() as ctx:
                        ctx.call(mujoco.mjr_uploadHField, physics.model.ptr,
                                 contexts.mujoco.ptr, int(hfield.element_id))
        # Bounds of the boxes, then the BVH of the world body, which holds the hfield geom too
        # (without boxes the hfield never moves).
        if self._boxes:
            refresh_box_bounds(physics, ids)

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Ground height (m) of the current terrain (MuJoCo's triangles on a heightfield)."""
        if self._terrain == "heightfield":
            return heightfield_height(self._grid, self._samples_m, x_m, y_m)
        return box_course_height(self._layouts[self._terrain], self._tops_m, x_m, y_m)

    def box_ground(self) -> tuple[BoxLayout, np.ndarray] | None:
        if self._terrain == "heightfield":
            return None
        return self._layouts[self._terrain], self._tops_m

    def heightfield_ground(self) -> tuple[HeightfieldGrid, np.ndarray] | None:
        if self._terrain != "heightfield":
            return None
        return self._grid, self._samples_m

    def obstacle_intervals_x(self) -> list[tuple[float, float]]:
        """World x intervals (m) of the current terrain: one per box, stairs flight or patch."""
        return list(self._shapes[self._terrain].intervals_x_m)

    @property
    def course_end_x_m(self) -> float:
        return self._shapes[self._terrain].course_end_x_m

    @property
    def boxes(self) -> list[mjcf.Element]:
        """All MJCF box geoms, ordered along x; the current terrain uses the first
        ``len(box_tops_m)``."""
        return list(self._boxes)

    @property
    def box_layout(self) -> BoxLayout | None:
        """The current box terrain's layout (None on the heightfield)."""
        return self._layouts.get(self._terrain)

    @property
    def box_tops_m(self) -> np.ndarray:
        """Top heights (m) of the current (or prepared) terrain's boxes (empty on the
        heightfield)."""
        return self._tops_m.copy()

    @property
    def hfield(self) -> mjcf.Element | None:
        """The MJCF hfield asset, rows along y, columns along x (None without "heightfield")."""
        return self._hfield

    @property
    def heightfield_geom(self) -> mjcf.Element | None:
        """The MJCF hfield geom (None without "heightfield")."""
        return self._hfield_geom

    @property
    def heightfield_grid(self) -> HeightfieldGrid | None:
        """The heightfield's sample grid (None without "heightfield")."""
        return self._grid

    @property
    def sample_heights_m(self) -> np.ndarray | None:
        """Heightfield sample heights (m), (nrow, ncol) with row i at y and column j at x, of
        its last draw (None without "heightfield")."""
        return None if self._samples_m is None else self._samples_m.copy()

    def _draw(self, random_state: np.random.RandomState) -> None:
        terrain, config = self._next_episode(random_state)
        drawn = KINDS[terrain].draw_m(config, random_state)
        if terrain == "heightfield":
            self._samples_m, self._tops_m = drawn, np.zeros(0)
        else:
            self._tops_m = drawn
        self._terrain = terrain

    def _box_state(self, n_boxes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Size, pos and sliding friction of every box for the current terrain (unused parked)."""
        size = np.full((n_boxes, 3), PARK_HALF_SIZE_M)
        pos = np.stack([_PARK_X_SPACING_M * np.arange(n_boxes), np.full(n_boxes, PARK_Y_M),
                        np.full(n_boxes, PARK_HALF_SIZE_M)], axis=1)
        friction = np.full(n_boxes, 1.0)
        layout = self._layouts.get(self._terrain)
        if layout is not None:
            used = layout.n_boxes
            size[:used], pos[:used] = layout.box_size_pos(self._tops_m)
            friction[:used] = layout.friction
        return size, pos, friction

    def _hfield_pos(self) -> tuple[float, float, float]:
        y = 0.0 if self._terrain == "heightfield" else PARK_Y_M
        return self._grid.centre_x_m, y, 0.0
