"""Thrown objects (paper Sec. IV robustness): a real cube body launched at the robot."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from dm_control import composer, mjcf

from loco_suite.arenas.base import TERRAIN_GEOM_GROUP
from loco_suite.arenas.terrain_kinds import TERRAIN_NAMES


@dataclass(frozen=True)
class ThrownObjectConfig:
    """A cube launched laterally at the trunk (paper code's robustness protocol).

    Fires once per trigger x (m) or time (s); before_obstacles_m adds a U(low, high) m trigger
    before each obstacle (the evaluation's protocol) on the before_obstacles_on terrains.
    """

    size_m: float = 0.1
    mass_kg: float = 3.0
    speed_mps: float = 10.0
    lateral_distance_m: float = 1.0
    height_above_base_m: float = 0.0
    trigger_x_m: tuple[float, ...] = ()
    trigger_time_s: tuple[float, ...] = ()
    park_y_m: float = 50.0
    before_obstacles_m: tuple[float, float] | None = None
    before_obstacles_on: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        for name in ("size_m", "mass_kg", "speed_mps", "lateral_distance_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        window = self.before_obstacles_m
        if window is not None and not (len(window) == 2 and 0.0 <= window[0] <= window[1]
                                       and np.isfinite(window[1])):
            raise ValueError(f"before_obstacles_m must be (low, high) with 0 <= low <= high, "
                             f"got {window}")
        terrains = self.before_obstacles_on
        if terrains is not None:
            if window is None:
                raise ValueError("before_obstacles_on needs before_obstacles_m, the (low, high) "
                                 "window of the triggers it places")
            if not isinstance(terrains, tuple | list) or not set(terrains) <= set(TERRAIN_NAMES):
                raise ValueError(f"before_obstacles_on must be a tuple of terrain names from "
                                 f"{TERRAIN_NAMES} (or None: all), got {terrains!r}")
            object.__setattr__(self, "before_obstacles_on", tuple(terrains))


class ThrownCube(composer.Entity):
    """A free cube that collides with the robot and the terrain and is seen by the rays."""

    def _build(self, config: ThrownObjectConfig = ThrownObjectConfig()) -> None:
        self._config = config
        self._mjcf_root = mjcf.RootElement(model="thrown_cube")
        half = 0.5 * config.size_m
        self._body = self._mjcf_root.worldbody.add("body", name="cube")
        self._geom = self._body.add(
            "geom", name="cube", type="box", size=(half, half, half), mass=config.mass_kg,
            rgba=(0.85, 0.15, 0.15, 1.0), contype=1, conaffinity=1, group=TERRAIN_GEOM_GROUP,
        )

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    def park(self, physics: mjcf.Physics) -> None:
        """Rest the cube on flat ground far to the side of the course."""
        half = 0.5 * self._config.size_m
        self.set_pose(physics, position=(0.0, self._config.park_y_m, half),
                      quaternion=(1.0, 0.0, 0.0, 0.0))
        self.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))

    def launch(self, physics: mjcf.Physics, base_pos: np.ndarray, side: float) -> None:
        """Place the cube beside `base_pos` (side +1: left, -1: right) and throw it at it."""
        cfg = self._config
        start = np.array(base_pos, float) + (0.0, side * cfg.lateral_distance_m,
                                             cfg.height_above_base_m)
        self.set_pose(physics, position=start, quaternion=(1.0, 0.0, 0.0, 0.0))
        self.set_velocity(physics, velocity=(0.0, -side * cfg.speed_mps, 0.0),
                          angular_velocity=np.zeros(3))


def obstacle_triggers_x(obstacle_intervals_x: list[tuple[float, float]], start_x_m: float,
                        window_m: tuple[float, float], rng: np.random.Generator
                        ) -> tuple[float, ...]:
    """One trigger x (m) U(window_m) before each obstacle whose trigger lies ahead of the start."""
    before = rng.uniform(*window_m, size=len(obstacle_intervals_x))
    triggers = [start - gap for (start, _), gap in zip(obstacle_intervals_x, before, strict=True)]
    return tuple(float(x) for x in triggers if x > start_x_m)


class ThrowSchedule:
    """Fires each trigger once per episode; returns which launches happen now (sorted prefix)."""

    def __init__(self, config: ThrownObjectConfig) -> None:
        self._config = config
        self._times_s = sorted(config.trigger_time_s)
        self.reset()  # the x triggers, the next ones and the launch count

    def reset(self, episode_triggers_x_m: tuple[float, ...] = ()) -> None:
        """A new episode: the config's triggers plus this episode's x triggers (m)."""
        self._xs_m: list[float] = sorted((*self._config.trigger_x_m, *episode_triggers_x_m))
        self._next_x = self._next_t = 0
        self.launches = 0

    @property
    def trigger_x_m(self) -> tuple[float, ...]:
        """This episode's x triggers (m), sorted: the config's and the per-episode ones."""
        return tuple(self._xs_m)

    def next_trigger(self) -> tuple[float, float]:
        """(x m, time s) of the next triggers not yet passed (inf when none): `due` is true
        exactly when the base x or the time reaches one."""
        x = self._xs_m[self._next_x] if self._next_x < len(self._xs_m) else math.inf
        t = self._times_s[self._next_t] if self._next_t < len(self._times_s) else math.inf
        return x, t

    def due(self, base_x_m: float, time_s: float) -> bool:
        fired_x, fired_t = self._next_x, self._next_t
        while self._next_x < len(self._xs_m) and base_x_m >= self._xs_m[self._next_x]:
            self._next_x += 1
        while self._next_t < len(self._times_s) and time_s >= self._times_s[self._next_t]:
            self._next_t += 1
        due = self._next_x > fired_x or self._next_t > fired_t
        self.launches += int(due)
        return due
