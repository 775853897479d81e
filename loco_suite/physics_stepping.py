"""Advance one control step of physics in a single call into C, keeping per-substep sensors."""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control.rl import control
from mujoco import rollout

_STATE_SPEC = mujoco.mjtState.mjSTATE_FULLPHYSICS
_DIVERGENCE_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQVEL,
                        mujoco.mjtWarning.mjWARN_BADQPOS)


class SubstepRunner:
    """Steps `n_substeps` physics steps with the current controls via `mujoco.rollout`.

    The controls in `data.ctrl` are held over the substeps (the PD law itself runs inside
    MuJoCo at every substep). After the call, `data` holds the final state and
    `sensordata` holds each substep's sensor readings, shape (n_substeps, nsensordata).
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, n_substeps: int) -> None:
        if n_substeps < 1:
            raise ValueError(f"n_substeps must be >= 1, got {n_substeps}")
        self._model = model
        self._data = data
        self.n_substeps = n_substeps
        self._state0 = np.empty((1, mujoco.mj_stateSize(model, _STATE_SPEC)))
        self._warmstart = np.empty((1, model.nv))
        self._controls = np.empty((1, n_substeps, model.nu))
        self._states = np.empty((1, n_substeps, self._state0.shape[1]))
        self.sensordata = np.empty((n_substeps, model.nsensordata))
        self._sensordata = self.sensordata.reshape(1, n_substeps, model.nsensordata)

    def step(self) -> np.ndarray:
        """Runs the substeps; raises `control.PhysicsError` if the physics diverged."""
        model, data = self._model, self._data
        mujoco.mj_getState(model, data, self._state0[0], _STATE_SPEC)
        self._warmstart[0] = data.qacc_warmstart
        self._controls[0] = data.ctrl
        rollout.rollout(
            [model], [data], self._state0, self._controls,
            control_spec=mujoco.mjtState.mjSTATE_CTRL, skip_checks=True,
            nstep=self.n_substeps, initial_warmstart=self._warmstart,
            state=self._states, sensordata=self._sensordata,
        )
        mujoco.mj_setState(model, data, self._states[0, -1], _STATE_SPEC)
        check_divergence(data)
        return self.sensordata


def check_divergence(data: mujoco.MjData) -> None:
    """Raises `control.PhysicsError` on MuJoCo's divergence warnings or a non-finite state."""
    bad = [w.name for w in _DIVERGENCE_WARNINGS if data.warning[w].number > 0]
    if bad or not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        raise control.PhysicsError(f"physics diverged at t={data.time:.3f} s: {bad or 'NaN'}")
