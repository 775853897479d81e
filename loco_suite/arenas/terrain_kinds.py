"""The four terrain kinds a terrain arena may hold: how each is laid out, drawn and raised."""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from loco_suite.arenas import layouts
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)

TerrainConfig = PlatformsConfig | HurdlesConfig | StairsConfig | HeightfieldConfig


@dataclasses.dataclass(frozen=True)
class TerrainKind:
    """One terrain: its config type, its layout (fixed by the config), its per-episode draw
    (box tops or heightfield samples, m) and its config at one obstacle height (m)."""

    config_type: type
    layout: Callable[[Any], layouts.BoxLayout | layouts.HeightfieldGrid]
    draw_m: Callable[[Any, np.random.RandomState], np.ndarray]
    with_height: Callable[[Any, float], Any]


KINDS: dict[str, TerrainKind] = {
    "platforms": TerrainKind(
        PlatformsConfig, lambda config: layouts.box_row(config, len(config.rises_m),
                                                        config.length_m),
        lambda config, random_state: np.array(config.rises_m, dtype=float),  # draws nothing
        lambda config, h: dataclasses.replace(config, rises_m=(h,) * len(config.rises_m))),
    "hurdles": TerrainKind(
        HurdlesConfig, lambda config: layouts.box_row(config, config.n_hurdles, config.run_m),
        lambda config, random_state: layouts.fixed_or_drawn_m(
            config.height_m, config.height_range_m, config.n_hurdles, random_state),
        lambda config, h: dataclasses.replace(config, height_m=h)),
    "heightfield": TerrainKind(HeightfieldConfig, layouts.heightfield_grid,
                               layouts.heightfield_samples_m,
                               lambda config, h: dataclasses.replace(config, max_height_m=h)),
    "stairs": TerrainKind(StairsConfig, layouts.stairs_layout, layouts.stairs_tops_m,
                          lambda config, h: dataclasses.replace(config, rise_m=h)),
}
"""Terrain name -> its kind. At height h every platform rises h, every hurdle is h high,
heightfield cells are U(0, h) and every stairs flight rises h per step."""

TERRAIN_NAMES = tuple(KINDS)
"""Terrains a MixedTerrain can become."""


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
