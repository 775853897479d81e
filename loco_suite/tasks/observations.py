"""Observation noise and the flat policy observation (108 or 268 floats, or 332 / 380 with the
rear heightmap), laid out by `loco_suite.tasks.observation_layout`'s table."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks.observation_layout import (  # noqa: F401 (the observation keys, re-exported)
    BASE_LINEAR_VELOCITY,
    COMMAND,
    FOOT_CONTACTS,
    GROUND_FRACTION,
    HEIGHTMAP,
    HISTORY_STEPS,
    IMU,
    JOINT_ANGLES,
    REAR_HEIGHTMAP,
    REFERENCE_CONTACTS,
    TARGET_DISPLACEMENT,
    WALKER_PREFIX,
)


@dataclass(frozen=True)
class NoiseConfig:
    """Zero-mean Gaussian sensor noise, std at 1x (paper code), times `noise_scale`.
    Linear velocity, reference contacts and the target are not sensor readings: no noise."""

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


def paper_observation(
    observation: Mapping[str, np.ndarray],
    heightmap_encoder: Callable[[np.ndarray], np.ndarray] | None = None,
) -> np.ndarray:
    """The paper's flat policy input (`observation_layout.PAPER_OBSERVATION`) from a dm_env
    observation dict; histories newest first, the heightmap as a latent if encoded."""
    vector = layout.flatten(layout.one_world(observation), layout.PAPER_OBSERVATION)[0]
    if heightmap_encoder is None:
        return vector
    heightmap = layout.field_slices(layout.PAPER_OBSERVATION)[HEIGHTMAP]
    latent = np.asarray(heightmap_encoder(vector[heightmap]), np.float64)
    return np.concatenate([vector[:heightmap.start], vector[heightmap.stop:], latent.ravel()])


def policy_observation(observation: Mapping[str, np.ndarray]) -> np.ndarray:
    """`paper_observation` (268 floats), then the rear heightmap's readings (m) when the env
    observes them (`LocomotionConfig.rear_heightmap`: 268 + 64 floats, or + 112 for "body").
    Of n worlds at once: `observation_layout.flatten(observation, POLICY_OBSERVATION)`."""
    return layout.flatten(layout.one_world(observation), layout.POLICY_OBSERVATION)[0]


PAPER_OBSERVATION_KEYS = tuple(f.key for f in layout.PAPER_OBSERVATION)
