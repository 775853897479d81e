"""Advance one control step of physics in a single call into C, keeping per-substep sensors.

Sensors with ``nsample = n_substeps`` keep each substep's reading in MuJoCo's history buffer
(MuJoCo >= 4.0.1), which gives the contact reward its per-substep foot contacts.
"""

from __future__ import annotations

import ctypes
import glob
import os
from collections.abc import Callable, Sequence

import mujoco
import numpy as np
from dm_control.rl import control

_DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                        mujoco.mjtWarning.mjWARN_BADQPOS)
_MUJOCO_LIBRARIES = ("libmujoco.so*", "libmujoco*.dylib", "mujoco.dll")
"""The MuJoCo library the bindings load, beside their package, by platform."""
_HISTORY_HEADER = 2
"""Each sensor's history block: 2 header slots, then n sample times, then n x dim values."""


def history_value_indices(model: mujoco.MjModel, sensor_ids: np.ndarray, n: int) -> np.ndarray:
    """Indices into `data.history` of the last `n` readings of scalar sensors, (n, len(ids))."""
    sensor_ids = np.asarray(sensor_ids, dtype=int)
    samples = model.sensor_history[sensor_ids, 0]
    if np.any(model.sensor_dim[sensor_ids] != 1) or np.any(samples != n):
        raise ValueError(f"sensors {sensor_ids.tolist()} must be scalar with nsample = {n}")
    start = model.sensor_historyadr[sensor_ids] + _HISTORY_HEADER + n
    return start[None, :] + np.arange(n)[:, None]


class SubstepRunner:
    """Steps `n_substeps` physics steps with the current controls in one `mj_step` call;
    each substep's `sensor_ids` readings lie at `history_indices` (ring order: a set, not a
    series)."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, n_substeps: int,
                 sensor_ids: np.ndarray) -> None:
        if n_substeps < 1:
            raise ValueError(f"n_substeps must be >= 1, got {n_substeps}")
        self._model = model
        self._data = data
        self.n_substeps = n_substeps
        self._history_indices = history_value_indices(model, sensor_ids, n_substeps)
        self._min_advance_s = (n_substeps - 0.5) * model.opt.timestep

    @property
    def history_indices(self) -> np.ndarray:
        """Indices into `data.history` of each substep's `sensor_ids` readings, (n_substeps,
        sensors)."""
        return self._history_indices

    def advance(self, pauses: Sequence[tuple[int, Callable[[], None]]] = ()) -> bool:
        """Runs the substeps, each `pauses` call after its substep count; False if diverged.
        MuJoCo resets diverged data inside `mj_step`, setting the time back: the test here."""
        data = self._data
        expected_time = data.time + self._min_advance_s
        done = 0
        for substep, call in pauses:
            if substep > done:
                mujoco.mj_step(self._model, data, substep - done)
                done = substep
            call()
        if self.n_substeps > done:
            mujoco.mj_step(self._model, data, self.n_substeps - done)
        return data.time >= expected_time

    def divergence(self) -> control.PhysicsError:
        """The error of an `advance` that returned False: MuJoCo's warnings, or its reset."""
        try:
            check_divergence(self._data)
        except control.PhysicsError as error:
            return error
        return control.PhysicsError(f"physics was reset by MuJoCo at t={self._data.time}")


def check_divergence(data: mujoco.MjData) -> None:
    """Raises `control.PhysicsError` on MuJoCo's divergence warnings or a non-finite state."""
    bad = [w.name for w in _DIVERGENCE_WARNINGS if data.warning[w].number > 0]
    if bad or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        raise control.PhysicsError(f"physics diverged at t={data.time:.3f} s: {bad or 'NaN'}")


def disable_mujoco_timer() -> bool:
    """Stops MuJoCo's per-stage clock (``mjcb_time``, 5-18 % of `mj_step`) in this process.
    The physics is bit-identical. Returns whether the clock is off."""
    folder = os.path.dirname(mujoco.__file__)
    for pattern in _MUJOCO_LIBRARIES:
        for path in glob.glob(os.path.join(folder, pattern)):
            try:
                ctypes.c_void_p.in_dll(ctypes.CDLL(path), "mjcb_time").value = None
            except (OSError, ValueError):
                continue
            if _timer_is_off():
                return True
    return False


def _timer_is_off() -> bool:
    """Whether `mj_step` leaves the step timer's duration at zero."""
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    return data.timer[mujoco.mjtTimer.mjTIMER_STEP].duration == 0.0
