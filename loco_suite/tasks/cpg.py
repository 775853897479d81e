"""Central pattern generator: four coupled Hopf oscillators producing reference foot contacts.

The step is the compiled `_hopf` kernel's (as in `reference.ReferenceBuffer`); state is
``(n, 4, 2)``, ``(x, y)`` per leg FR, FL, RR, RL.
"""

from __future__ import annotations

import cmath
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks import _hopf

LEG_NAMES = ("FR", "FL", "RR", "RL")
DEFAULT_LOOKAHEADS = (0, 1, 2, 10, 50)
INTEGRATORS = ("exponential", "euler")
_Validated = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.complex128]]


def _check_duty(duty: ArrayLike) -> NDArray[np.float64]:
    duty = np.array(duty, dtype=np.float64)
    if not np.all((duty > 0.0) & (duty < 1.0)):
        raise ValueError(f"duty factor must lie in the open interval (0, 1), got {duty}")
    return duty


@dataclass(frozen=True)
class CPGConfig:
    """Hopf-oscillator parameters (paper Eq. (3), coupling Eq. (4)); defaults are the paper's.

    Paper's gamma is unused (as in its code). "euler" with one substep is the paper's scheme
    (runs fast by ~(w dt)^2 / 6); "exponential" rotates exactly by exp(-i w h), a split step.
    """

    alpha: float = 10.0
    mu: float = 1.0
    b: float = 50.0
    coupling: float = 1.0
    control_dt_s: float = 0.025
    integration_substeps: int = 4
    integrator: str = "exponential"
    gait_transition_s: float = 1.0
    """Time a `ReferenceBuffer` takes to move an offset by pi on a gait change."""

    def __post_init__(self) -> None:
        if self.integration_substeps < 1:
            raise ValueError("integration_substeps must be >= 1")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; valid: {INTEGRATORS}")
        if not (self.control_dt_s > 0.0 and self.gait_transition_s > 0.0):
            raise ValueError("control_dt_s and gait_transition_s must be > 0")

    def kernel_params(self) -> tuple[float, int, float, float, float, float, bool]:
        """(substep h_s, substeps, alpha, mu^2, b, coupling, exponential) for `_hopf`."""
        return (self.control_dt_s / self.integration_substeps, self.integration_substeps,
                self.alpha, self.mu**2, self.b, self.coupling, self.integrator == "exponential")


@dataclass(frozen=True)
class Gait:
    """A gait as data: per-leg phase offsets (FR, FL, RR, RL) and a default duty factor.
    The phase decreases in time, so a larger offset lags."""

    name: str
    phase_offsets_rad: tuple[float, float, float, float]
    duty_factor: float = 0.5

    def __post_init__(self) -> None:
        if len(self.phase_offsets_rad) != 4:
            raise ValueError("phase_offsets_rad needs 4 values (FR, FL, RR, RL)")
        object.__setattr__(self, "phase_offsets_rad", tuple(map(float, self.phase_offsets_rad)))
        _check_duty(self.duty_factor)


_PI = float(np.pi)
GAITS: dict[str, Gait] = {
    # Paper: diagonal pairs (FR & RL, FL & RR) together, the two pairs half a cycle apart.
    "trot": Gait("trot", (_PI, 0.0, 0.0, _PI), 0.5),
    # Lateral-sequence four-beat walk: stance onsets RL, FL, RR, FR a quarter cycle apart.
    "walk": Gait("walk", (1.5 * _PI, 0.5 * _PI, _PI, 0.0), 0.75),
    # Same-side pairs (FR & RR, FL & RL) together, left and right half a cycle apart.
    "pace": Gait("pace", (_PI, 0.0, _PI, 0.0), 0.5),
    # Front pair together, rear pair together, half a cycle apart.
    "bound": Gait("bound", (_PI, _PI, 0.0, 0.0), 0.5),
    # All four legs together.
    "pronk": Gait("pronk", (0.0, 0.0, 0.0, 0.0), 0.5),
}


def get_gait(name: str) -> Gait:
    """The gait called ``name``; ValueError naming the valid gaits otherwise."""
    try:
        return GAITS[name]
    except KeyError:
        raise ValueError(f"unknown gait {name!r}; valid gaits: {sorted(GAITS)}") from None


def _command(n: int, frequency_hz: ArrayLike, duty_factor: ArrayLike,
             phase_offsets_rad: ArrayLike) -> _Validated:
    """Validate and broadcast: (n, 1) frequency, (n, 1) duty, (n, 4) rotors exp(i phi)."""
    freq = np.array(frequency_hz, dtype=np.float64)  # copies: caches must not see later edits
    if not np.all(np.isfinite(freq) & (freq > 0.0)):
        raise ValueError(f"frequency_hz must be finite and > 0 (valid range (0, inf)), got {freq}")
    duty = _check_duty(duty_factor)
    offsets = np.asarray(phase_offsets_rad, dtype=np.float64)
    if offsets.shape not in ((4,), (n, 4)) or not np.all(np.isfinite(offsets)):
        raise ValueError(f"phase_offsets_rad must be finite with shape (4,) or ({n}, 4)")
    try:
        freq = np.broadcast_to(freq, (n,))[:, None]
        duty = np.broadcast_to(duty, (n,))[:, None]
    except ValueError:
        raise ValueError(f"frequency_hz and duty_factor must be scalars or shape ({n},)") from None
    return freq, duty, np.broadcast_to(np.exp(1j * offsets), (n, 4))


def _to_complex(state: ArrayLike) -> NDArray[np.complex128]:
    state = np.asarray(state, dtype=np.float64)
    if state.ndim != 3 or state.shape[1:] != (4, 2):
        raise ValueError(f"state must have shape (n, 4, 2), got {state.shape}")
    return np.ascontiguousarray(state[..., 0] + 1j * state[..., 1])


def cpg_step(state: ArrayLike, frequency_hz: ArrayLike, duty_factor: ArrayLike,
             phase_offsets_rad: ArrayLike, config: CPGConfig = CPGConfig()
             ) -> NDArray[np.float64]:
    """Advance ``state`` (n, 4, 2) by one control step; returns a new array.
    Offsets moved abruptly by pi can stall on an unstable equilibrium; `ReferenceBuffer` ramps."""
    z = _to_complex(state)
    freq, duty, rotors = _command(z.shape[0], frequency_hz, duty_factor, phase_offsets_rad)
    _hopf.advance(z, np.ascontiguousarray(freq[:, 0]), np.ascontiguousarray(duty[:, 0]),
                  np.ascontiguousarray(rotors), config.kernel_params())
    return np.stack([z.real, z.imag], axis=-1)


def contacts_from_state(state: ArrayLike) -> NDArray[np.float64]:
    """Reference contacts (n, 4): +1.0 (stance) where atan2(y, x) > 0, else -1.0 (swing)."""
    z = _to_complex(state)
    out = np.empty(z.shape)
    _hopf.contacts(z, out)
    return out


def initial_state(initial_phase_rad: float, gait: str, mu: float = 1.0) -> list[complex]:
    """The four oscillators at radius ``mu``: leg 0 at ``initial_phase_rad``, the others by
    the gait's offsets (the phase-locked state an episode starts from)."""
    offsets = get_gait(gait).phase_offsets_rad
    return [mu * cmath.exp(1j * (initial_phase_rad + phi - offsets[0])) for phi in offsets]
