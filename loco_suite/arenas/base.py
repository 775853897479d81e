"""Base class of every loco_suite arena: global physics options and the terrain query."""

from __future__ import annotations

import abc
import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from dm_control import composer

if TYPE_CHECKING:
    from loco_suite.arenas.layouts import BoxLayout, HeightfieldGrid

_BASE_XML = os.path.join(os.path.dirname(__file__), "base.xml")

TERRAIN_GEOM_GROUP = 0
"""Geom group of everything a ray scan may see (terrain and thrown objects)."""


@dataclass(frozen=True)
class GroundConfig:
    """Ground plane shared by all arenas (MuJoCo takes the larger friction: the feet's 0.8)."""

    size_m: tuple[float, float] = (30.0, 30.0)
    friction: float = 0.8
    x_offset_m: float = 10.0


class LocoArena(composer.Arena, abc.ABC):
    """A composer arena with loco_suite's physics options and a vectorised height query."""

    TERRAIN_NAME: ClassVar[str]
    """The terrain this arena is ("flat", "platforms", "hurdles", "heightfield", "stairs")."""

    def _build(self, name: str = "arena", ground: GroundConfig = GroundConfig()) -> None:
        super()._build(name=name, xml_path=_BASE_XML)
        self._ground_config = ground
        half_x, half_y = ground.size_m
        self._mjcf_root.worldbody.add(
            "geom", name="ground", type="plane", size=(half_x, half_y, 0.25),
            pos=(ground.x_offset_m, 0.0, 0.0), material="grid",
            friction=(ground.friction, 0.02, 0.01), group=TERRAIN_GEOM_GROUP, contype=0,
            conaffinity=1)

    @abc.abstractmethod
    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Ground height (m) at world points (x, y), vectorised; broadcasts its inputs."""

    def box_ground(self) -> tuple[BoxLayout, np.ndarray] | None:
        """The current ground as boxes on flat ground, (layout, tops (m)), so that a batch of
        arenas can answer height queries at once (`layouts.box_courses_height`); None when it
        is not (a heightfield): ask `terrain_height`."""
        return None

    def heightfield_ground(self) -> tuple[HeightfieldGrid, np.ndarray] | None:
        """The current ground as one heightfield patch on flat ground, (grid, samples (m)), for
        batched height queries (`layouts.heightfields_height`); None when it is not."""
        return None

    @property
    def current_terrain(self) -> str:
        """The terrain of the current episode (one name for single-terrain arenas)."""
        return self.TERRAIN_NAME

    def obstacle_intervals_x(self) -> list[tuple[float, float]]:
        """World x intervals (m) occupied by obstacles, ordered along the course."""
        return []

    @property
    def course_end_x_m(self) -> float:
        """World x (m) after which the ground stays flat: the end of the last obstacle."""
        return max((end for _, end in self.obstacle_intervals_x()), default=0.0)

    def prepare_episode(self, random_state: np.random.RandomState) -> None:
        """Draw the next episode's terrain before the task places the walker (flat: nothing)."""
