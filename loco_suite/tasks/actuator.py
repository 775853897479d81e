"""The A1 motor's torque-speed envelope and dry friction, for `LocomotionConfig.actuator`.

Driving torque falls linearly from the peak at standstill to 0 at no-load speed; braking keeps
the peak (the paper clips at the peak alone). Set once per control step from joint velocities.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.walkers.a1 import TORQUE_LIMIT_NM

A1_NO_LOAD_SPEED_RADPS = 21.0
"""The A1 joint's top speed (rad/s), where no torque is left to drive it."""
A1_JOINT_FRICTION_NM = 0.2
"""Dry (Coulomb) friction per joint (N m), as common A1 models take it."""


@dataclass(frozen=True)
class ActuatorModel:
    """Torque-speed envelope (peak torque N m, no-load speed rad/s) and joint dry friction."""

    peak_torque_nm: float = TORQUE_LIMIT_NM
    no_load_speed_radps: float = A1_NO_LOAD_SPEED_RADPS
    friction_loss_nm: float = A1_JOINT_FRICTION_NM

    def __post_init__(self) -> None:
        for name in ("peak_torque_nm", "no_load_speed_radps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.friction_loss_nm) and self.friction_loss_nm >= 0.0):
            raise ValueError(f"friction_loss_nm must be finite and >= 0, "
                             f"got {self.friction_loss_nm}")


def torque_limits(joint_velocity_radps: ArrayLike, model: ActuatorModel
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(lowest, highest) torque (N m) each motor can give at `joint_velocity_radps` (...):
    driving with the velocity, peak * (1 - |v| / no-load speed), at least 0; against it, peak."""
    v = np.asarray(joint_velocity_radps, dtype=np.float64)
    driving = model.peak_torque_nm * np.clip(1.0 - np.abs(v) / model.no_load_speed_radps,
                                             0.0, 1.0)
    peak = np.full(v.shape, model.peak_torque_nm)
    return np.where(v < 0.0, -driving, -peak), np.where(v > 0.0, driving, peak)
