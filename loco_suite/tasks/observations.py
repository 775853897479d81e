"""Observation noise and the paper's flat observation layout (108 or 268 floats)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

WALKER_PREFIX = "a1/"
HISTORY_STEPS = 3

# Keys of the dm_env observation dict (composer prefixes walker observables with "a1/").
BASE_LINEAR_VELOCITY = WALKER_PREFIX + "base_linear_velocity"
JOINT_ANGLES = WALKER_PREFIX + "joints_pos"
HEIGHTMAP = WALKER_PREFIX + "heightmap"
REAR_HEIGHTMAP = WALKER_PREFIX + "rear_heightmap"
FOOT_CONTACTS = WALKER_PREFIX + "foot_contacts"
IMU = "imu"
REFERENCE_CONTACTS = "reference_contacts"
TARGET_DISPLACEMENT = "target_displacement"
COMMAND = "command"


@dataclass(frozen=True)
class NoiseConfig:
    """Zero-mean Gaussian sensor noise, std at 1x (paper code), times `noise_scale`.

    The paper's robustness table uses scales 1, 5, 10 and 25. Linear velocity, reference
    contacts and the target carry no noise (they are not sensor readings in the paper).
    """

    noise_scale: float = 1.0
    joint_angle_rad: float = 0.01
    joint_velocity_radps: float = 0.1
    roll_pitch_rad: float = 0.01
    angular_velocity_radps: float = 0.1
    heightmap_m: float = 0.005

    def __post_init__(self) -> None:
        for name, value in vars(self).items():
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")


def gaussian_corruptor(
    std: np.ndarray | float, noise_rng: Callable[[], np.random.Generator]
) -> Callable | None:
    """A composer corruptor adding N(0, std) drawn from `noise_rng()`, the task's noise stream.

    A stream of its own (not the environment's random state) keeps the terrain, commands
    and CPG phases of a seed the same whatever the noise scale, so noise studies compare
    like with like.
    """
    std = np.asarray(std, dtype=float)
    if not np.any(std > 0):
        return None

    def corrupt(value, random_state):
        return value + std * noise_rng().standard_normal(np.shape(value))

    return corrupt


def paper_observation(
    observation: Mapping[str, np.ndarray],
    heightmap_encoder: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """The paper's flat policy input from a dm_env observation dict.

    Order (paper code): base linear velocity (3), IMU history newest first (15), joint-angle
    history newest first (36), reference contacts (20), target displacement (2), then the
    heightmap latent (32) if an encoder is given (108 floats) or the raw heightmap (192;
    268 floats). Composer buffers keep the newest entry last, hence the reversal.
    """
    vector = paper_observation_batch({key: np.asarray(observation[key])[None]
                                      for key in PAPER_OBSERVATION_KEYS})[0]
    if heightmap_encoder is None:
        return vector
    latent = np.asarray(heightmap_encoder(vector[-np.size(observation[HEIGHTMAP]):]), np.float64)
    return np.concatenate([vector[:-np.size(observation[HEIGHTMAP])], latent.ravel()])


def policy_observation(observation: Mapping[str, np.ndarray]) -> np.ndarray:
    """`paper_observation` (268 floats), then the rear heightmap's readings (m) when the env
    observes them (`LocomotionConfig.rear_heightmap`: 268 + 64 floats, or + 112 for "body")."""
    vector = paper_observation(observation)
    if REAR_HEIGHTMAP not in observation:
        return vector
    return np.concatenate([vector, np.asarray(observation[REAR_HEIGHTMAP], np.float64)])


def policy_observation_batch(observation: Mapping[str, np.ndarray]) -> np.ndarray:
    """`policy_observation` of n envs at once (e.g. `LocomotionBatch.observation`)."""
    vectors = paper_observation_batch(observation)
    if REAR_HEIGHTMAP not in observation:
        return vectors
    return np.concatenate([vectors, np.asarray(observation[REAR_HEIGHTMAP], np.float64)],
                          axis=1)


PAPER_OBSERVATION_KEYS = (BASE_LINEAR_VELOCITY, IMU, JOINT_ANGLES, REFERENCE_CONTACTS,
                          TARGET_DISPLACEMENT, HEIGHTMAP)


def paper_observation_batch(observation: Mapping[str, np.ndarray]) -> np.ndarray:
    """`paper_observation` (raw heightmap, 268 floats) of n envs at once: every entry has a
    leading axis of n (e.g. `LocomotionBatch.observation`); returns (n, 268) float64."""
    n = len(observation[HEIGHTMAP])
    parts = [
        observation[BASE_LINEAR_VELOCITY],
        np.asarray(observation[IMU])[:, ::-1],
        np.asarray(observation[JOINT_ANGLES])[:, ::-1],
        observation[REFERENCE_CONTACTS],
        observation[TARGET_DISPLACEMENT],
        observation[HEIGHTMAP],
    ]
    return np.concatenate([np.asarray(p, np.float64).reshape(n, -1) for p in parts], axis=1)
