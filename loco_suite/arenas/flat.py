"""Flat ground."""

from __future__ import annotations

import numpy as np

from loco_suite.arenas.base import LocoArena
from loco_suite.arenas.layouts import NO_BOXES, BoxLayout


class Flat(LocoArena):
    """An infinite-looking flat plane with a skybox and lighting."""

    TERRAIN_NAME = "flat"

    def terrain_height(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        return np.zeros(np.broadcast(np.asarray(x_m), np.asarray(y_m)).shape)

    def box_ground(self) -> tuple[BoxLayout, np.ndarray]:
        return NO_BOXES, np.zeros(0)
