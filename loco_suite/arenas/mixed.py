"""One arena that becomes platforms, hurdles, a heightfield or stairs, at any height, per episode.

A :class:`TerrainCourse` of several terrains: compiled once with the union of their geoms, and
each episode parks those of the others. Each terrain is drawn exactly as its own arena draws it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np

from loco_suite.arenas.base import GroundConfig
from loco_suite.arenas.course import TerrainCourse
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)
from loco_suite.arenas.terrain_kinds import (
    KINDS,
    TERRAIN_NAMES,
    Selection,
    SelectionFn,
    TerrainConfig,
    UniformSelection,
    check_terrains,
    is_real,
)


class MixedTerrain(TerrainCourse):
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
        configs: dict[str, TerrainConfig] = {}
        for terrain in self._terrains:
            config_type = KINDS[terrain].config_type
            config = given[terrain] if given[terrain] is not None else config_type()
            if not isinstance(config, config_type):
                raise TypeError(f"{terrain} must be a {config_type.__name__} (got {config!r})")
            configs[terrain] = config
        if selection_fn == "uniform":
            selection_fn = UniformSelection(self._terrains)
        elif selection_fn is not None and not callable(selection_fn):
            raise TypeError("selection_fn must be 'uniform', None or a callable "
                            f"(random_state) -> (terrain, height_m or None) (got {selection_fn!r})")
        self._selection_fn = selection_fn
        self._requested: Selection | None = None
        self._height_m: float | None = None
        self._current_config = configs[self._terrains[0]]
        self._build_course(configs, random_state)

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
    def current_height_m(self) -> float | None:
        """The height the current (or prepared) episode was selected at; None: the config's."""
        return self._height_m

    @property
    def current_config(self) -> TerrainConfig:
        """The current terrain's config with the selected height applied."""
        return self._current_config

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

    def _next_episode(self, random_state: np.random.RandomState) -> tuple[str, TerrainConfig]:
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
            config = KINDS[terrain].with_height(config, height_m)
        self._height_m, self._current_config = height_m, config
        return terrain, config
