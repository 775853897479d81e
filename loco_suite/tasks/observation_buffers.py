"""`ObservationBuffers`: the policy observables of N worlds, histories, noise and rays included.

Serves the composer task, a batch and the deploy controller. Histories are newest last,
zero-padded at reset; each world's noise is one draw per step in `NOISY_KEYS` order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from loco_suite.tasks import _observations
from loco_suite.tasks import observations as keys
from loco_suite.tasks.observation_layout import (
    FOOT_CONTACT_FORCE_N,
    ObservationField,
    field,
    noise_std,
)
from loco_suite.walkers.ray_grid import RayGridConfig, fill_holes

if TYPE_CHECKING:  # the randomisation applies its draws through MuJoCo; only its config here
    from loco_suite.tasks.randomization import Randomization

OBSERVATION_KEYS = (keys.IMU, keys.REFERENCE_CONTACTS, keys.TARGET_DISPLACEMENT, keys.COMMAND,
                    keys.BASE_LINEAR_VELOCITY, keys.FOOT_CONTACTS, keys.HEIGHTMAP,
                    keys.JOINT_ANGLES)
"""The task's observables, in the observation dict's order."""
REAR_OBSERVATION_KEYS = OBSERVATION_KEYS + (keys.REAR_HEIGHTMAP,)
"""The same with `LocomotionConfig.rear_heightmap`."""
NOISY_KEYS = (keys.IMU, keys.HEIGHTMAP, keys.JOINT_ANGLES, keys.REAR_HEIGHTMAP)
"""The observables with sensor noise, in the order of each step's draw."""


def _buffer_shape(row: ObservationField) -> tuple[int, ...]:
    """One world's buffer of a layout row: (history, *shape), or shape without history."""
    return (row.history, *row.shape) if row.history > 1 else row.shape


class ObservationBuffers:
    """Observation buffers of n worlds (`buffers`, composer's keys, leading axis n) and their
    update after each control step (`update`) or reset (`update(..., reset=index)`)."""

    def __init__(self, num_envs: int, noise, grid: RayGridConfig,
                 rear_grid: RayGridConfig | None, num_lookaheads: int,
                 errors: Randomization | None = None) -> None:
        n = num_envs
        self._errors = errors if errors is not None and errors.sensor_errors else None
        self._imu_bias = np.zeros((n, 5))  # roll, pitch (rad), body rates (rad/s)
        self._map_offset_m = np.zeros(n)
        self._map_drift_mps = np.zeros(n)
        self._grid, self._rear_grid = grid, rear_grid
        # Per-env shape of each observable: the layout table's, history first; the task sets
        # the look-aheads and the ray grids (cast flat), the rear heightmap only with its grid.
        shapes = {key: _buffer_shape(field(key)) for key in OBSERVATION_KEYS}
        legs = field(keys.REFERENCE_CONTACTS).shape[1:]
        shapes[keys.REFERENCE_CONTACTS] = (num_lookaheads, *legs)
        shapes[keys.HEIGHTMAP] = (grid.num_rays,)
        if rear_grid is not None:
            shapes[keys.REAR_HEIGHTMAP] = (rear_grid.num_rays,)
        self.keys = tuple(shapes)
        self.buffers = {key: np.zeros((n, *shape)) for key, shape in shapes.items()}
        self._noise_std = {key: noise_std(key, noise) for key in NOISY_KEYS}  # the layout's
        self._noise_slices: dict[str, slice] = {}
        start = 0
        for key in NOISY_KEYS:
            if key in shapes and np.any(self._noise_std[key] > 0):
                self._noise_slices[key] = slice(start, start + shapes[key][-1])
                start += shapes[key][-1]
        self._noise_size = start
        self.noise_rngs: list[np.random.Generator] = [np.random.default_rng() for _ in range(n)]
        """Each world's noise stream (its task re-seeds it at every episode)."""
        self._rear = rear_grid is not None
        # `_observations.write`'s noise: each key's std and the offset of its draws (-1: none).
        self._stds = [np.ascontiguousarray(self._noise_std[key], np.float64) for key in NOISY_KEYS]
        self._offsets = tuple(self._noise_slices[key].start if key in self._noise_slices else -1
                              for key in NOISY_KEYS)
        self._none = np.zeros((n, 0))  # an absent input or output

    def set_errors(self, index: int, draws: dict) -> None:
        """World `index`'s sensor errors this episode (`randomization.draw_dynamics`)."""
        self._imu_bias[index, :2] = draws.get("imu_bias_rad", 0.0)
        self._imu_bias[index, 2:] = draws.get("gyro_bias_radps", 0.0)
        self._map_offset_m[index] = draws.get("heightmap_offset_m", 0.0)
        self._map_drift_mps[index] = draws.get("heightmap_drift_mps", 0.0)

    def _map_errors(self, heights: np.ndarray, time_s: np.ndarray,
                    grid: RayGridConfig) -> np.ndarray:
        """An elevation map's errors on the readings (n, rays) of `grid`: the episode's offset
        and drift, then outliers and holes drawn per step from each world's stream; holes
        reach the policy in-painted (`ray_grid.fill_holes`), as the deploy controller's do."""
        errors = self._errors
        heights = heights + (self._map_offset_m + self._map_drift_mps * time_s)[:, None]
        holes = np.zeros(heights.shape, bool) if errors.heightmap_hole_fraction else None
        for i, rng in enumerate(self.noise_rngs):
            if holes is not None:
                holes[i] = rng.random(heights.shape[1]) < errors.heightmap_hole_fraction
            if errors.heightmap_outlier_fraction:
                out = rng.random(heights.shape[1]) < errors.heightmap_outlier_fraction
                heights[i, out] += errors.heightmap_outlier_m * rng.choice((-1.0, 1.0),
                                                                           out.sum())
        return heights if holes is None else fill_holes(heights, holes, grid)

    def _noise(self, rows: np.ndarray | range) -> np.ndarray:
        """(len(rows), draws) standard normals, each row from its world's generator."""
        noise = np.zeros((len(rows), self._noise_size))
        if self._noise_size:
            for k, i in enumerate(rows):
                self.noise_rngs[i].standard_normal(out=noise[k])
        return noise

    def update(self, *, frame: np.ndarray, joint_angles: np.ndarray,
               base_velocity: np.ndarray, touch: np.ndarray, heights: np.ndarray,
               rear_heights: np.ndarray | None, reference_contacts: np.ndarray,
               target_world: np.ndarray, diverged: np.ndarray, time_s: np.ndarray,
               reset: int | None = None) -> None:
        """The observables after a step from the state and heightmap readings (m): `frame`
        (n, 8) `orientation.body_frame`s, `base_velocity` (n, >= 6) linear (world) then angular
        (body) velocity; `diverged` rows keep their values. `reset` writes one row's first
        observation, whose noise is the second of two draws (as composer's reset, keeping each
        seed's noise stream). One call of the compiled `_observations.write`."""
        obs = self.buffers
        n = frame.shape[0]
        if reset is None:
            keep = ~diverged
            noise = self._noise(range(n))
        else:
            keep = np.zeros(n, bool)
            keep[reset] = True
            self._noise(range(reset, reset + 1))
            noise = np.zeros((n, self._noise_size))
            noise[reset] = self._noise(range(reset, reset + 1))
            for key in (keys.IMU, keys.JOINT_ANGLES):
                obs[key][reset] = 0.0
        rear = rear_heights if self._rear else self._none
        if self._errors is not None:
            heights = self._map_errors(heights, time_s, self._grid)
            if self._rear:
                rear = self._map_errors(rear, time_s, self._rear_grid)
        c = np.ascontiguousarray
        _observations.write(
            keep, c(frame), c(base_velocity), c(joint_angles), c(target_world), c(touch),
            c(heights), c(rear), self._imu_bias if self._errors is not None else self._none,
            noise, *self._stds, c(reference_contacts), obs[keys.IMU], obs[keys.JOINT_ANGLES],
            obs[keys.HEIGHTMAP], obs[keys.REAR_HEIGHTMAP] if self._rear else self._none,
            obs[keys.BASE_LINEAR_VELOCITY], obs[keys.FOOT_CONTACTS],
            obs[keys.REFERENCE_CONTACTS], obs[keys.TARGET_DISPLACEMENT], self._offsets,
            reset is None, FOOT_CONTACT_FORCE_N)
