"""The four terrain kinds a mixed arena or curriculum may select, and how to select them."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np

from loco_suite.arenas import layouts
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)

TERRAIN_NAMES = ("platforms", "hurdles", "heightfield", "stairs")
"""Terrains a MixedTerrain can become."""

BOX_LAYOUTS: dict[str, tuple[Callable, Callable]] = {
    "platforms": (layouts.platforms_layout, layouts.platforms_tops_m),
    "hurdles": (layouts.hurdles_layout, layouts.hurdles_tops_m),
    "stairs": (layouts.stairs_layout, layouts.stairs_tops_m),
}
"""Box terrain name -> (layout(config), tops_m(config, random_state))."""

TerrainConfig = PlatformsConfig | HurdlesConfig | StairsConfig | HeightfieldConfig

CONFIG_TYPES = {"platforms": PlatformsConfig, "hurdles": HurdlesConfig,
                "heightfield": HeightfieldConfig, "stairs": StairsConfig}


def with_height(config: TerrainConfig, height_m: float) -> TerrainConfig:
    """The config at one obstacle height, as the arenas' ``set_difficulty``: every platform
    rises height_m, every hurdle is height_m high, every stairs flight rises height_m per step,
    heightfield cells are U(0, height_m)."""
    if isinstance(config, PlatformsConfig):
        return dataclasses.replace(config, rises_m=(height_m,) * len(config.rises_m))
    if isinstance(config, HurdlesConfig):
        return dataclasses.replace(config, height_m=height_m)
    if isinstance(config, StairsConfig):
        return dataclasses.replace(config, rise_m=height_m)
    if isinstance(config, HeightfieldConfig):
        return dataclasses.replace(config, max_height_m=height_m)
    raise TypeError(f"not a terrain config: {config!r}")


Selection = tuple[str, float | None]
SelectionFn = Callable[[np.random.RandomState], Selection]


class UniformSelection:
    """Selection function: one of the terrains uniformly, at the config's own heights.
    Draws nothing for a single terrain, so its stream matches the single-terrain arena's."""

    def __init__(self, terrains: Sequence[str]) -> None:
        self._terrains = tuple(terrains)

    def __call__(self, random_state: np.random.RandomState) -> Selection:
        if len(self._terrains) == 1:
            return self._terrains[0], None
        return self._terrains[int(random_state.randint(len(self._terrains)))], None


def is_real(value: object) -> bool:
    """Whether `value` is a finite real number (not a bool)."""
    return (isinstance(value, numbers.Real) and not isinstance(value, bool)
            and math.isfinite(value))


def check_terrains(terrains: Sequence[str]) -> tuple[str, ...]:
    """`terrains` (one name or several) as a tuple; ValueError naming the valid ones."""
    if isinstance(terrains, str):
        terrains = (terrains,)
    terrains = tuple(terrains)
    valid = ", ".join(TERRAIN_NAMES)
    if not terrains:
        raise ValueError(f"terrains must name at least one of: {valid}")
    unknown = [t for t in terrains if t not in TERRAIN_NAMES]
    if unknown:
        raise ValueError(f"unknown terrain(s) {', '.join(map(repr, unknown))}; valid terrains: "
                         f"{valid}")
    if len(set(terrains)) != len(terrains):
        raise ValueError(f"terrains must not repeat a terrain (got {terrains!r})")
    return terrains
