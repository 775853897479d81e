"""The trunk's orientation read from quaternions (`orientation.body_frame`): its angles and
rotation-matrix elements against MuJoCo's own conversion."""

import math

import mujoco
import numpy as np
import pytest

from loco_suite.tasks.orientation import (
    HEADING,
    ROLL_PITCH_YAW,
    TILT,
    UPRIGHT,
    body_frame,
    quaternion_to_roll_pitch_yaw,
    upright_z,
)


def _quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """R = Rz(yaw) Ry(pitch) Rx(roll) as a unit quaternion (w, x, y, z)."""
    out = np.zeros(4)
    mujoco.mju_euler2Quat(out, np.array([roll, pitch, yaw]), "XYZ")
    return out


def test_angles_of_a_known_rotation():
    angles = (0.1, -0.2, 2.5)
    np.testing.assert_allclose(quaternion_to_roll_pitch_yaw(_quat(*angles)), angles, atol=1e-12)


def test_matrix_elements_are_mujocos():
    rng = np.random.default_rng(0)
    quats = rng.normal(size=(50, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    frames = body_frame(quats)
    for quat, frame in zip(quats, frames, strict=True):
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, quat)
        r = matrix.reshape(3, 3)
        np.testing.assert_allclose(frame[TILT], [r[2, 0], r[2, 1]], atol=1e-12)
        np.testing.assert_allclose(frame[HEADING], [r[0, 0], r[1, 0]], atol=1e-12)
        assert frame[UPRIGHT] == pytest.approx(r[2, 2], abs=1e-12)
        roll, pitch, yaw = frame[ROLL_PITCH_YAW]
        assert yaw == pytest.approx(math.atan2(r[1, 0], r[0, 0]), abs=1e-12)
        assert pitch == pytest.approx(-math.asin(r[2, 0]), abs=1e-12)


def test_one_quaternion_and_a_batch_agree_and_bad_shapes_are_named():
    quat = _quat(0.3, 0.0, -1.0)
    assert upright_z(quat) == pytest.approx(math.cos(0.3))
    np.testing.assert_array_equal(body_frame(quat[None])[0], body_frame(quat))
    with pytest.raises(ValueError, match=r"\(\.\.\., 4\)"):
        body_frame(np.zeros(3))
