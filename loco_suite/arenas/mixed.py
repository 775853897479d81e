"""One arena that becomes platforms, hurdles, a heightfield or stairs, at any height, per episode.

Compiled once with the union of geoms; each episode rewrites the boxes in the model, parks
unused geoms at ``PARK_Y_M`` and refreshes their collision bounds. Terrains are drawn by
:mod:`loco_suite.arenas.layouts` exactly as their own arenas draw them.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from dm_control import mjcf

from loco_suite.arenas import layouts
from loco_suite.arenas.base import TERRAIN_GEOM_GROUP, GroundConfig, LocoArena
from loco_suite.arenas.box_course import (
    OBSTACLE_MATERIAL,
    as_random_state,
    refresh_body_bvh,
    refresh_box_bounds,
)
from loco_suite.arenas.layouts import BoxLayout, HeightfieldGrid
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)
from loco_suite.arenas.terrain_kinds import (
    BOX_LAYOUTS,
    CONFIG_TYPES,
    TERRAIN_NAMES,
    Selection,
    SelectionFn,
    TerrainConfig,
    UniformSelection,
    check_terrains,
    is_real,
    with_height,
)

PARK_Y_M = 500.0
"""World y (m) of parked geoms: far beyond the 30 m ground plane, feet, rays and throws."""

PARK_HALF_SIZE_M = 0.05
"""Half size (m) of a parked box (small bounds: nothing to test against)."""

_PARK_X_SPACING_M = 0.5
"""Parked boxes stand in index order along x, so the compiled BVH splits them as layouts do."""


class MixedTerrain(LocoArena):
    """Platforms, hurdles, heightfield or stairs, chosen per episode without recompiling.

    ``selection_fn`` maps the random state to (terrain, height_m or None) per draw ("uniform":
    ``mixed_trot``; None: keep). height_m sets every rise or hurdle; heightfield cells U(0, h).
    """

    def _build(self, terrains: Sequence[str] = TERRAIN_NAMES, *,
               platforms: PlatformsConfig | None = None, hurdles: HurdlesConfig | None = None,
               heightfield: HeightfieldConfig | None = None, stairs: StairsConfig | None = None,
               selection_fn: SelectionFn | Literal["uniform"] | None = "uniform",
               name: str = "mixed", ground: GroundConfig = GroundConfig(),
               random_state: int | np.random.RandomState = 0) -> None:
        super()._build(name=name, ground=ground)
        self._terrains = check_terrains(terrains)
        given = {"platforms": platforms, "hurdles": hurdles, "heightfield": heightfield,
                 "stairs": stairs}
        self._configs: dict[str, TerrainConfig] = {}
        for terrain in self._terrains:
            config = given[terrain] if given[terrain] is not None else CONFIG_TYPES[terrain]()
            if not isinstance(config, CONFIG_TYPES[terrain]):
                raise TypeError(f"{terrain} must be a {CONFIG_TYPES[terrain].__name__} "
                                f"(got {config!r})")
            self._configs[terrain] = config
        if selection_fn == "uniform":
            selection_fn = UniformSelection(self._terrains)
        elif selection_fn is not None and not callable(selection_fn):
            raise TypeError("selection_fn must be 'uniform', None or a callable "
                            f"(random_state) -> (terrain, height_m or None) (got {selection_fn!r})")
        self._selection_fn = selection_fn

        self._layouts = {t: BOX_LAYOUTS[t][0](self._configs[t])
                         for t in self._terrains if t in BOX_LAYOUTS}
        self._grid = (layouts.heightfield_grid(self._configs["heightfield"])
                      if "heightfield" in self._configs else None)
        ground_x = ground.x_offset_m + ground.size_m[0]
        for terrain in self._terrains:
            end = self._course_end_of(terrain)
            if end > ground_x:
                raise ValueError(f"{terrain} course ends at x = {end:.2f} m, beyond the "
                                 f"ground plane's edge at {ground_x:.2f} m")

        # The first episode's terrain (compiled into the model as drawn).
        self._terrain, self._height_m = self._terrains[0], None
        self._config = self._configs[self._terrain]
        self._tops_m = np.zeros(0)
        self._samples_m = np.zeros((self._grid.nrow, self._grid.ncol)) if self._grid else None
        if self._terrain in BOX_LAYOUTS:
            self._tops_m = BOX_LAYOUTS[self._terrain][1](self._config,
                                                         as_random_state(random_state))
        self._requested: Selection | None = None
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
                size=(half_x, half_y, cfg.elevation_m, layouts.HFIELD_BASE_DEPTH_M))
            self._hfield_geom = self._mjcf_root.worldbody.add(
                "geom", name="heightfield", type="hfield", hfield=self._hfield,
                pos=self._hfield_pos(), material=OBSTACLE_MATERIAL, friction=(cfg.friction,),
                group=TERRAIN_GEOM_GROUP, contype=0, conaffinity=1)

    @property
    def terrains(self) -> tuple[str, ...]:
        """The enabled terrains."""
        return self._terrains

    def config(self, terrain: str) -> TerrainConfig:
        """The config an enabled terrain was built with (before any selected height)."""
        self._check_enabled(terrain)
        return self._configs[terrain]

    def select(self, terrain: str, height_m: float | None = None) -> None:
        """Make the next drawn episode this terrain at this height, instead of ``selection_fn``
        (None: the config's own heights); drops a prepared episode."""
        self._requested = self.check_selection(terrain, height_m)
        self._pending = False

    @property
    def current_terrain(self) -> str:
        """The terrain of the current (or prepared) episode."""
        return self._terrain

    @property
    def current_height_m(self) -> float | None:
        """The height the current (or prepared) episode was selected at; None: the config's."""
        return self._height_m

    @property
    def current_config(self) -> TerrainConfig:
        """The current terrain's config with the selected height applied."""
        return self._config

    def prepare_episode(self, random_state: np.random.RandomState) -> None:
        """Select and draw the next episode's terrain now; :meth:`initialize_episode` writes it."""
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
                    self._samples_m.ravel() / self._config.elevation_m)
                layouts.upload_hfield_if_rendering(physics, int(hfield.element_id))
        # Bounds of the boxes, then the BVH of the world body, which holds the hfield geom too.
        if self._boxes:
            refresh_box_bounds(physics, ids)
        elif self._hfield_geom is not None:
            refresh_body_bvh(physics, int(model.geom_bodyid[
                physics.bind(self._hfield_geom).element_id]))

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        if self._terrain == "heightfield":
            return layouts.heightfield_height(self._grid, self._samples_m, x_m, y_m)
        return layouts.box_course_height(self._layouts[self._terrain], self._tops_m, x_m, y_m)

    def box_ground(self) -> tuple[BoxLayout, np.ndarray] | None:
        if self._terrain == "heightfield":
            return None
        return self._layouts[self._terrain], self._tops_m

    def heightfield_ground(self) -> tuple[HeightfieldGrid, np.ndarray] | None:
        if self._terrain != "heightfield":
            return None
        return self._grid, self._samples_m

    def obstacle_intervals_x(self) -> list[tuple[float, float]]:
        """The current terrain's obstacle x intervals (one per box obstacle, or the patch)."""
        if self._terrain == "heightfield":
            return [(float(self._grid.origin_xy_m[0]), self._grid.end_x_m)]
        return list(self._layouts[self._terrain].intervals_x_m)

    @property
    def course_end_x_m(self) -> float:
        return self._course_end_of(self._terrain)

    @property
    def boxes(self) -> list[mjcf.Element]:
        """All MJCF box geoms; the current box terrain uses the first ``len(box_tops_m)``."""
        return list(self._boxes)

    @property
    def box_layout(self) -> BoxLayout | None:
        """The current box terrain's layout (None on the heightfield)."""
        return self._layouts.get(self._terrain)

    @property
    def box_tops_m(self) -> np.ndarray:
        """Top heights (m) of the current terrain's boxes (empty on the heightfield)."""
        return self._tops_m.copy()

    @property
    def hfield(self) -> mjcf.Element | None:
        """The MJCF hfield asset (None without "heightfield")."""
        return self._hfield

    @property
    def heightfield_geom(self) -> mjcf.Element | None:
        """The MJCF hfield geom (None without "heightfield")."""
        return self._hfield_geom

    @property
    def heightfield_grid(self) -> HeightfieldGrid | None:
        return self._grid

    @property
    def sample_heights_m(self) -> np.ndarray | None:
        """Heightfield sample heights (m), (nrow, ncol), of its last draw (None without it)."""
        return None if self._samples_m is None else self._samples_m.copy()

    def _course_end_of(self, terrain: str) -> float:
        if terrain == "heightfield":
            return self._grid.end_x_m
        return self._layouts[terrain].course_end_x_m

    def _check_enabled(self, terrain: str) -> None:
        if terrain not in self._terrains:
            known = "" if terrain in TERRAIN_NAMES else " (unknown terrain)"
            raise ValueError(f"terrain {terrain!r}{known} is not enabled; enabled terrains: "
                             f"{', '.join(self._terrains)}")

    def check_selection(self, terrain: str, height_m: float | None) -> Selection:
        """(terrain, height) as `select` would take it; raises naming the valid choices."""
        self._check_enabled(terrain)
        if height_m is None:
            return terrain, None
        if terrain == "heightfield":
            top = self._configs["heightfield"].elevation_m
            valid = (is_real(height_m) and 0.0 <= height_m <= top)
            valid_range = f"in [0, elevation_m = {top}] m"
        else:
            valid = is_real(height_m) and height_m > 0.0
            valid_range = "> 0 m"
        if not valid:
            raise ValueError(f"height_m for {terrain} must be None (the config's heights) or "
                             f"{valid_range} (got {height_m!r})")
        return terrain, float(height_m)

    def _draw(self, random_state: np.random.RandomState) -> None:
        if self._requested is not None:
            (terrain, height_m), self._requested = self._requested, None
        elif self._selection_fn is not None:
            selection = self._selection_fn(random_state)
            try:
                terrain, height_m = selection
            except (TypeError, ValueError):
                raise ValueError("selection_fn must return (terrain, height_m or None) "
                                 f"(got {selection!r})") from None
            terrain, height_m = self.check_selection(terrain, height_m)
        else:
            terrain, height_m = self._terrain, self._height_m
        config = self._configs[terrain]
        if height_m is not None:
            config = with_height(config, height_m)
        if terrain == "heightfield":
            self._samples_m = layouts.heightfield_samples_m(config, random_state)
            self._tops_m = np.zeros(0)
        else:
            self._tops_m = BOX_LAYOUTS[terrain][1](config, random_state)
        self._terrain, self._height_m, self._config = terrain, height_m, config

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
