"""The trunk's orientation as the task reads it, from unit quaternions (w, x, y, z) (..., 4).

Pure functions for one (4,) or (n, 4): roll, pitch, yaw, and the rotation-matrix elements
the rewards and fall test read.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _components(quat: ArrayLike) -> tuple[NDArray[np.float64], ...]:
    q = np.asarray(quat, dtype=np.float64)
    return q[..., 0], q[..., 1], q[..., 2], q[..., 3]


def tilt_components(quat: ArrayLike) -> NDArray[np.float64]:
    """(R20, R21) (..., 2). Row 2 of R is the world up axis in the body frame, so these are
    its body-x and body-y components (the world-z components of the body's x and y axes);
    both vanish when the trunk is level."""
    w, x, y, z = _components(quat)
    out = np.empty(w.shape + (2,))
    out[..., 0], out[..., 1] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x)
    return out


def heading_components(quat: ArrayLike) -> NDArray[np.float64]:
    """(R00, R10) (..., 2): the world-xy components of the body's x axis (forward)."""
    w, x, y, z = _components(quat)
    out = np.empty(w.shape + (2,))
    out[..., 0], out[..., 1] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z)
    return out


def upright_z(quat: ArrayLike) -> NDArray[np.float64] | float:
    """R22 (...): the world-z component of the body's up axis, 1 when level."""
    _, x, y, _ = _components(quat)
    return 1.0 - 2.0 * (x * x + y * y)


def _roll_pitch_yaw(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(min(1.0, max(-1.0, 2.0 * (w * y - x * z))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quaternion_to_roll_pitch_yaw(quat: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a unit quaternion (w, x, y, z), R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return np.array(_roll_pitch_yaw(*(float(v) for v in quat)))


def quaternions_to_roll_pitch_yaw(quats: np.ndarray) -> np.ndarray:
    """`quaternion_to_roll_pitch_yaw` of each row of ``quats`` (n, 4): (n, 3) rad.
    Row by row with `math`: numpy's SIMD arctan2/arcsin differ from libm's in the last bit."""
    return np.array([_roll_pitch_yaw(*row) for row in quats.tolist()]).reshape(-1, 3)
