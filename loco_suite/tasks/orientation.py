"""The trunk's orientation as the task reads it, from unit quaternions (w, x, y, z) (..., 4).

Pure functions for one (4,) or (n, 4): roll, pitch, yaw, and the rotation-matrix elements
the rewards and fall test read, all from one call of the compiled `_orientation` kernel
(`body_frame`; libm's atan2 and asin, as Python's math module).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks import _orientation

ROLL_PITCH_YAW = slice(0, 3)
"""`body_frame`'s columns of roll, pitch, yaw (rad), R = Rz(yaw) Ry(pitch) Rx(roll)."""
YAW = 2
"""Its column of yaw."""
TILT = slice(3, 5)
"""Its columns (R20, R21): row 2 of R is the world up axis in the body frame, so these are
its body-x and body-y components (the world-z components of the body's x and y axes); both
vanish when the trunk is level."""
HEADING = slice(5, 7)
"""Its columns (R00, R10): the world-xy components of the body's x axis (forward)."""
UPRIGHT = 7
"""Its column R22: the world-z component of the body's up axis, 1 when level."""


def body_frame(quat: ArrayLike) -> NDArray[np.float64]:
    """(..., 8): roll, pitch, yaw, R20, R21, R00, R10, R22 of each quaternion (columns
    `ROLL_PITCH_YAW`, `TILT`, `HEADING`, `UPRIGHT`)."""
    q = np.ascontiguousarray(quat, dtype=np.float64)
    if q.shape[-1:] != (4,):
        raise ValueError(f"quaternions must have shape (..., 4), got {q.shape}")
    out = np.empty(q.shape[:-1] + (8,))
    _orientation.frame(q, out)
    return out


def tilt_components(quat: ArrayLike) -> NDArray[np.float64]:
    """(R20, R21) (..., 2) (`TILT`)."""
    return body_frame(quat)[..., TILT]


def heading_components(quat: ArrayLike) -> NDArray[np.float64]:
    """(R00, R10) (..., 2): the world-xy components of the body's x axis (forward)."""
    return body_frame(quat)[..., HEADING]


def upright_z(quat: ArrayLike) -> NDArray[np.float64] | float:
    """R22 (...): the world-z component of the body's up axis, 1 when level."""
    value = body_frame(quat)[..., UPRIGHT]
    return float(value) if value.ndim == 0 else value


def quaternion_to_roll_pitch_yaw(quat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a unit quaternion (w, x, y, z), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return body_frame(quat)[ROLL_PITCH_YAW]


def quaternions_to_roll_pitch_yaw(quats: np.ndarray) -> np.ndarray:
    """`quaternion_to_roll_pitch_yaw` of each row of ``quats`` (n, 4): (n, 3) rad."""
    return body_frame(quats).reshape(-1, 8)[:, ROLL_PITCH_YAW]
