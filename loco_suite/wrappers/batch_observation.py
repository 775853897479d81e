"""`BatchObservables`: the observables `Locomotion` enables, updated for N sub-envs at once.

The batch's own buffers in composer's keys and shapes (histories shifted in place), the ray
grids cast in one call per grid, and the sensor noise drawn from each sub-env's own generator
in composer's order, so that a batched sub-env observes what its composer task would.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from loco_suite.tasks import observations as keys
from loco_suite.tasks.commands import to_yaw_frame
from loco_suite.tasks.locomotion import LocomotionConfig
from loco_suite.tasks.observation_layout import noise_std
from loco_suite.walkers.a1 import FOOT_CONTACT_FORCE_N
from loco_suite.walkers.batch_scan import BatchRayCaster
from loco_suite.walkers.heightmap import HeightmapScanner

OBSERVATION_KEYS = (keys.IMU, keys.REFERENCE_CONTACTS, keys.TARGET_DISPLACEMENT, keys.COMMAND,
                    keys.BASE_LINEAR_VELOCITY, keys.FOOT_CONTACTS, keys.HEIGHTMAP,
                    keys.JOINT_ANGLES)
"""The observables `Locomotion` enables, in composer's update order (the noise draw order:
imu, heightmap, joint angles)."""
REAR_OBSERVATION_KEYS = OBSERVATION_KEYS + (keys.REAR_HEIGHTMAP,)
"""The same with `LocomotionConfig.rear_heightmap` (its noise drawn last)."""
NOISY_KEYS = (keys.IMU, keys.HEIGHTMAP, keys.JOINT_ANGLES, keys.REAR_HEIGHTMAP)
"""The observables with sensor noise (`observation_layout`'s fields with a `noise`), in
composer's draw order (its update order, not the policy vector's)."""


class _RayGrid:
    """One ray grid of every sub-env: its scanner (all sub-envs' alike) and batched caster."""

    def __init__(self, scanners: Sequence[HeightmapScanner], models: Sequence,
                 datas: Sequence) -> None:
        self.scanner = scanners[0]
        self.caster = BatchRayCaster(scanners, models, datas)

    def heights(self, base_pos: np.ndarray, yaw: np.ndarray, cast: np.ndarray,
                blind_m: float | None) -> np.ndarray:
        """Readings (n, rays) m of the sub-envs; rows not `cast` read as missing; all
        `blind_m` if set (`LocomotionConfig.blind_heightmap_m`)."""
        n, num_rays = base_pos.shape[0], self.scanner.config.num_rays
        if blind_m is not None:
            return np.full((n, num_rays), blind_m)
        geom_id, dist = np.full((n, num_rays), -1, np.int32), np.zeros((n, num_rays))
        self.caster.cast(base_pos, yaw, cast, geom_id, dist)
        return self.scanner.heights(dist, geom_id)


class BatchObservables:
    """Observation buffers of n sub-envs (`buffers`, composer's keys, leading axis n) and
    their update after each control step."""

    def __init__(self, spec: Mapping[str, object], config: LocomotionConfig,
                 walkers: Sequence, models: Sequence, datas: Sequence) -> None:
        n = len(walkers)
        self.keys = tuple(spec)  # OBSERVATION_KEYS, or REAR_OBSERVATION_KEYS
        self.buffers = {key: np.zeros((n, *spec[key].shape)) for key in self.keys}
        self._blind_m = walkers[0].blind_heightmap_m  # None unless the task is blind
        noise = config.effective_noise
        self._noise_std = {key: noise_std(key, noise) for key in NOISY_KEYS}  # the layout's
        self._noise_slices: dict[str, slice] = {}
        start = 0
        for key in NOISY_KEYS:  # composer's draw order
            if key in spec and np.any(self._noise_std[key] > 0):
                self._noise_slices[key] = slice(start, start + spec[key].shape[-1])
                start += spec[key].shape[-1]
        self._noise_size = start
        self._noise_rngs: list[np.random.Generator | None] = [None] * n
        self._front = _RayGrid([w.scanner for w in walkers], models, datas)
        self._rear = (_RayGrid([w.rear_scanner for w in walkers], models, datas)
                      if keys.REAR_HEIGHTMAP in spec else None)

    def load(self, index: int, observation: Mapping[str, np.ndarray],
             noise_rng: np.random.Generator) -> None:
        """Sub-env `index`'s first observation after its reset, and its task's noise source."""
        for key in self.keys:
            self.buffers[key][index] = observation[key]
        self._noise_rngs[index] = noise_rng
        self._front.caster.reset(index)
        if self._rear is not None:
            self._rear.caster.reset(index)

    def _noise(self, n: int) -> np.ndarray:
        """(n, draws) standard normals, each row from its sub-env's generator."""
        noise = np.zeros((n, self._noise_size))
        if self._noise_size:
            for i, rng in enumerate(self._noise_rngs):
                rng.standard_normal(out=noise[i])
        return noise

    def update(self, *, base_pos: np.ndarray, roll_pitch_yaw: np.ndarray, joint_angles: np.ndarray,
               lin_vel: np.ndarray, ang_vel: np.ndarray, touch: np.ndarray,
               reference_contacts: np.ndarray, target_world: np.ndarray,
               diverged: np.ndarray) -> None:
        """The observables after a step; a `diverged` row keeps its last values (its state
        may be non-finite; it is reset next)."""
        obs = self.buffers
        n = base_pos.shape[0]
        noise = self._noise(n)

        def noisy(key: str, value: np.ndarray) -> np.ndarray:
            part = self._noise_slices.get(key)
            return value if part is None else value + self._noise_std[key] * noise[:, part]

        roll, pitch, yaw = roll_pitch_yaw.T
        cast = ~diverged
        keep = slice(None) if cast.all() else cast  # no masked copies when every row is kept
        heights = self._front.heights(base_pos, yaw, cast, self._blind_m)
        imu = noisy(keys.IMU, np.column_stack([roll, pitch, ang_vel]))
        joints = noisy(keys.JOINT_ANGLES, joint_angles)
        for key, new in ((keys.IMU, imu), (keys.JOINT_ANGLES, joints)):
            history = obs[key]
            history[keep, :-1] = history[keep, 1:]
            history[keep, -1] = new[keep]
        obs[keys.HEIGHTMAP][keep] = noisy(keys.HEIGHTMAP, heights)[keep]
        if self._rear is not None:
            rear = self._rear.heights(base_pos, yaw, cast, self._blind_m)
            obs[keys.REAR_HEIGHTMAP][keep] = noisy(keys.REAR_HEIGHTMAP, rear)[keep]
        velocity = np.column_stack([to_yaw_frame(lin_vel[:, :2], yaw), lin_vel[:, 2]])
        obs[keys.BASE_LINEAR_VELOCITY][keep] = velocity[keep]
        obs[keys.FOOT_CONTACTS][keep] = np.where(touch > FOOT_CONTACT_FORCE_N, 1.0, -1.0)[keep]
        obs[keys.REFERENCE_CONTACTS][:] = reference_contacts
        obs[keys.TARGET_DISPLACEMENT][keep] = to_yaw_frame(target_world, yaw)[keep]
