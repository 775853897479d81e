"""`ReferenceBuffer`: the CPG reference contacts of N envs from t to t + max(lookaheads).

As the paper's code, each step appends one state integrated with the command expected then.
A step is one call of the compiled `_hopf.step` (~2 us at N = 1).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from loco_suite.tasks import _hopf
from loco_suite.tasks.cpg import (
    DEFAULT_LOOKAHEADS,
    CPGConfig,
    contacts_from_state,
    get_gait,
    initial_state,
)

CommandAt = Callable[[int], tuple[float, float, str]]
"""k -> (frequency_hz, duty_factor, gait name) for the step from t + k to t + k + 1."""


class ReferenceBuffer:
    """Reference contacts of `num_envs` CPGs at t .. t + max(lookaheads).
    Gait changes ramp the offsets by at most pi per `config.gait_transition_s` (a jump stalls)."""

    def __init__(self, num_envs: int, lookaheads: Sequence[int] = DEFAULT_LOOKAHEADS,
                 config: CPGConfig = CPGConfig()) -> None:
        self.lookaheads = [int(k) for k in lookaheads]
        if not self.lookaheads or min(self.lookaheads) < 0:
            raise ValueError(f"lookaheads must be integers >= 0, got {lookaheads}")
        self.config = config
        self.num_envs = int(num_envs)
        self.horizon = max(self.lookaheads)
        self._lookahead_rows = np.array(self.lookaheads, np.intp)
        self._z = np.zeros((num_envs, 4), np.complex128)
        self._offsets_rad = np.zeros((num_envs, 4))
        self._rotors = np.ones((num_envs, 4), np.complex128)  # exp(i offsets)
        self._contacts = np.zeros((num_envs, self.horizon + 1, 4))
        self._max_offset_step_rad = math.pi * config.control_dt_s / config.gait_transition_s
        self._params = config.kernel_params()
        # One env's command at the horizon's end, as `_hopf.step` takes it (`step_env`).
        self._one_frequency, self._one_duty = np.zeros(1), np.zeros(1)
        self._one_offsets = np.zeros((1, 4))

    def reset(self, index: int, initial_phase_rad: float, command_at: CommandAt,
              state_xy: np.ndarray | None = None) -> None:
        """Env `index` anew: leg 0 at `initial_phase_rad`, the others by the gait's offsets,
        radius mu (`cpg.initial_state`), or the oscillators at `state_xy` (4, 2) if given;
        then rolled over the horizon with `command_at(k)`."""
        _, _, gait = command_at(0)
        offsets = get_gait(gait).phase_offsets_rad
        self._offsets_rad[index] = offsets
        self._rotors[index] = [complex(math.cos(phi), math.sin(phi)) for phi in offsets]
        if state_xy is None:
            self._z[index] = initial_state(initial_phase_rad, gait, self.config.mu)
        else:
            state_xy = np.asarray(state_xy, np.float64).reshape(4, 2)
            self._z[index] = state_xy[:, 0] + 1j * state_xy[:, 1]
        rows = slice(index, index + 1)
        self._contacts[rows] = contacts_from_state(self.horizon_state[rows])[:, None]
        for k in range(self.horizon):
            self.step_env(index, *command_at(k))

    def load(self, index: int, other: ReferenceBuffer, row: int = 0) -> None:
        """Continue `other`'s env `row` (e.g. a task's, just reset) as env `index`."""
        if other.horizon != self.horizon:
            raise ValueError(f"buffer horizon {other.horizon} != {self.horizon}")
        self._z[index], self._contacts[index] = other._z[row], other._contacts[row]
        self._offsets_rad[index], self._rotors[index] = other._offsets_rad[row], other._rotors[row]

    def step(self, frequency_hz: np.ndarray, duty_factor: np.ndarray,
             target_offsets_rad: np.ndarray) -> None:
        """Moves every env one control step on; the float64 arguments, (n,), (n,) and (n, 4),
        are the commands expected at the horizon's end, horizon - 1 steps from the new time."""
        self._step(slice(None), frequency_hz, duty_factor, target_offsets_rad)

    def step_env(self, index: int, frequency_hz: float, duty_factor: float, gait: str) -> None:
        """Moves env `index` alone one control step on, with the command (frequency, duty
        factor, gait name) expected at its horizon's end (a composer task's step)."""
        self._one_frequency[0], self._one_duty[0] = frequency_hz, duty_factor
        self._one_offsets[0] = get_gait(gait).phase_offsets_rad
        self._step(slice(index, index + 1), self._one_frequency, self._one_duty,
                   self._one_offsets)

    def _step(self, rows: slice, frequency_hz: np.ndarray, duty_factor: np.ndarray,
              target_offsets_rad: np.ndarray) -> None:
        _hopf.step(self._z[rows], self._offsets_rad[rows], self._rotors[rows],
                   self._contacts[rows], frequency_hz, duty_factor, target_offsets_rad,
                   self._max_offset_step_rad, self._params)

    @property
    def horizon_state(self) -> np.ndarray:
        """The oscillator state (n, 4, 2) at the horizon's end (t with lookaheads (0,))."""
        return np.stack([self._z.real, self._z.imag], axis=-1)

    @property
    def phase_offsets_rad(self) -> np.ndarray:
        """The offsets (n, 4) in use at the horizon's end; mid-transition, between gaits'."""
        return self._offsets_rad.copy()

    def reference_contacts(self) -> np.ndarray:
        """(n, len(lookaheads), 4) contacts, +1 stance / -1 swing; rows t + lookaheads."""
        return self._contacts[:, self._lookahead_rows]

