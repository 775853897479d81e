"""A rolling buffer of future CPG states: reference contacts at look-aheads, O(1) per step.

The paper's code rolls its reference buffer 51 steps ahead; each control step drops the
oldest state and appends one new one, integrated with the command expected at that future
time, so a known command schedule is reflected in the look-aheads. The single-env step is
scalar complex arithmetic (tested equal to `cpg.cpg_step`) because numpy's per-call overhead
on four oscillators costs ~190 us per control step against ~25 us here.
"""

from __future__ import annotations

import cmath
import math
from collections.abc import Callable, Sequence

import numpy as np

from loco_suite.tasks.cpg import (
    DEFAULT_LOOKAHEADS,
    CPGConfig,
    advance_rotated,
    contacts_from_state,
    get_gait,
)

CommandAt = Callable[[int], tuple[float, float, str]]
"""k -> (frequency_hz, duty_factor, gait name) for the step from t + k to t + k + 1."""


def advance_single(
    z: list[complex], frequency_hz: float, duty_factor: float,
    offsets_rad: Sequence[float], config: CPGConfig,
) -> list[complex]:
    """One control step of the four coupled oscillators of one env (paper Eqs. (3)-(4))."""
    h = config.control_dt_s / config.integration_substeps
    stance_speed = math.pi * frequency_hz / duty_factor
    swing_speed = math.pi * frequency_hz / (1.0 - duty_factor)
    rotors = [cmath.exp(1j * phi) for phi in offsets_rad]
    inverse = [r.conjugate() for r in rotors]
    alpha, mu2, b, k = config.alpha, config.mu**2, config.b, config.coupling
    exponential = config.integrator == "exponential"
    limit = 60.0
    for _ in range(config.integration_substeps):
        pooled = z[0] * inverse[0] + z[1] * inverse[1] + z[2] * inverse[2] + z[3] * inverse[3]
        new = []
        for zi, rotor in zip(z, rotors, strict=True):
            by = min(max(b * zi.imag, -limit), limit)
            e = math.exp(-by)
            w = (stance_speed + swing_speed * e) / (1.0 + e)
            growth = alpha * (mu2 - (zi.real * zi.real + zi.imag * zi.imag))
            coupling = k * (rotor * pooled - zi)
            if exponential:
                new.append((zi + h * (growth * zi + coupling)) * cmath.exp(complex(0.0, -w * h)))
            else:
                new.append(zi + h * (complex(growth, -w) * zi + coupling))
        z = new
    return z


class ReferenceBuffer:
    """Future CPG states from t to t + max(lookaheads) for one env."""

    def __init__(
        self, lookaheads: Sequence[int] = DEFAULT_LOOKAHEADS, config: CPGConfig = CPGConfig()
    ) -> None:
        self.lookaheads = tuple(int(k) for k in lookaheads)
        if not self.lookaheads or min(self.lookaheads) < 0:
            raise ValueError(f"lookaheads must be integers >= 0, got {lookaheads}")
        self.config = config
        self._horizon = max(self.lookaheads)
        self._states: list[list[complex]] = []
        self._contacts = np.empty((self._horizon + 1, 4))
        self._offsets_rad = [0.0] * 4  # offsets in use at the horizon's end
        self._max_offset_step_rad = math.pi * config.control_dt_s / config.gait_transition_s

    def reset(self, initial_phase_rad: float, command_at: CommandAt) -> None:
        """Leg 0 at `initial_phase_rad`, the others by the gait offsets, radius mu."""
        _, _, gait = command_at(0)
        offsets = get_gait(gait).phase_offsets_rad
        self._offsets_rad = list(offsets)
        z0 = [self.config.mu * cmath.exp(1j * (initial_phase_rad + phi - offsets[0]))
              for phi in offsets]
        self._states = [z0]
        for k in range(self._horizon):
            self._states.append(self._advance(self._states[-1], command_at(k)))
        self._contacts = self._contacts_of(self._states)

    def step(self, command_at: CommandAt) -> None:
        """Moves time one control step on; `command_at(k)` is relative to the new time."""
        self._states.append(self._advance(self._states[-1], command_at(self._horizon - 1)))
        self._states.pop(0)
        self._contacts[:-1] = self._contacts[1:]
        self._contacts[-1] = [1.0 if z.imag > 0.0 or (z.imag == 0.0 and z.real < 0.0) else -1.0
                              for z in self._states[-1]]  # = contacts_from_state, scalar

    def _advance(self, z: list[complex], command: tuple[float, float, str]) -> list[complex]:
        """One step at the commanded frequency and duty; on a gait change the phase offsets
        move toward the new gait's the shorter way, by at most pi per
        `config.gait_transition_s` (as `cpg.CentralPatternGenerator`): a jump of pi can
        leave the oscillators on an unstable equilibrium of the coupling."""
        frequency_hz, duty_factor, gait = command
        limit = self._max_offset_step_rad
        for leg, target in enumerate(get_gait(gait).phase_offsets_rad):
            gap = math.remainder(target - self._offsets_rad[leg], 2.0 * math.pi)
            self._offsets_rad[leg] += min(max(gap, -limit), limit)
        return advance_single(z, frequency_hz, duty_factor, self._offsets_rad, self.config)

    @staticmethod
    def _contacts_of(states: list[list[complex]]) -> np.ndarray:
        array = np.array([[[z.real, z.imag] for z in s] for s in states])
        return contacts_from_state(array)

    def horizon(self) -> tuple[list[complex], np.ndarray, list[float]]:
        """(state at the horizon's end (4 complex), contacts (horizon + 1, 4), phase offsets
        (rad) in use there): what `ReferenceBatch.load` needs to continue this buffer."""
        return list(self._states[-1]), self._contacts.copy(), list(self._offsets_rad)

    @property
    def state(self) -> np.ndarray:
        """The current oscillator state (4, 2)."""
        return np.array([[z.real, z.imag] for z in self._states[0]])

    def reference_contacts(self) -> np.ndarray:
        """(len(lookaheads), 4) contacts, +1 stance / -1 swing; rows t + lookaheads."""
        return self._contacts[list(self.lookaheads)]


class ReferenceBatch:
    """The horizon ends of N `ReferenceBuffer`s, advanced together as numpy (`LocomotionBatch`).

    Keeps each env's contacts from t to t + max(lookaheads) and the oscillator state and phase
    offsets at the horizon's end; a step is the same maths as `ReferenceBuffer.step` (offsets
    ramped the shorter way, then one CPG step), for all envs in one call.
    """

    def __init__(self, num_envs: int, lookaheads: Sequence[int] = DEFAULT_LOOKAHEADS,
                 config: CPGConfig = CPGConfig()) -> None:
        self.lookaheads = [int(k) for k in lookaheads]
        self.config = config
        horizon = max(self.lookaheads)
        self._z = np.zeros((num_envs, 4), np.complex128)
        self._offsets_rad = np.zeros((num_envs, 4))
        self._rotors = np.ones((num_envs, 4), np.complex128)  # exp(i offsets)
        self._contacts = np.zeros((num_envs, horizon + 1, 4))
        self._max_offset_step_rad = math.pi * config.control_dt_s / config.gait_transition_s

    def load(self, index: int, buffer: ReferenceBuffer) -> None:
        """Continue `buffer` (one env's, just reset) in row `index`."""
        z, contacts, offsets = buffer.horizon()
        if contacts.shape != self._contacts.shape[1:]:
            raise ValueError(f"buffer horizon {contacts.shape[0] - 1} != "
                             f"{self._contacts.shape[1] - 1}")
        self._z[index], self._contacts[index], self._offsets_rad[index] = z, contacts, offsets
        self._rotors = np.exp(1j * self._offsets_rad)

    def step(self, frequency_hz: np.ndarray, duty_factor: np.ndarray,
             target_offsets_rad: np.ndarray) -> None:
        """Moves every env one control step on; the arguments, (n,), (n,) and (n, 4), are the
        commands expected at the horizon's end (`ReferenceBuffer.step`'s `command_at`)."""
        gap = target_offsets_rad - self._offsets_rad
        gap -= 2.0 * math.pi * np.rint(gap / (2.0 * math.pi))  # math.remainder, vectorised
        limit = self._max_offset_step_rad
        ramp = np.clip(gap, -limit, limit)
        self._offsets_rad += ramp
        if np.any(ramp):  # a gait transition: new rotors, as advance_oscillators computes them
            self._rotors = np.exp(1j * self._offsets_rad)
        self._z = advance_rotated(self._z, frequency_hz, duty_factor, self._rotors, self.config)
        self._contacts[:, :-1] = self._contacts[:, 1:]
        self._contacts[:, -1] = contacts_from_state(np.stack([self._z.real, self._z.imag], -1))

    def reference_contacts(self) -> np.ndarray:
        """(n, len(lookaheads), 4) contacts, +1 stance / -1 swing; rows t + lookaheads."""
        return self._contacts[:, self.lookaheads]
