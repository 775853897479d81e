"""Central pattern generator: four coupled Hopf oscillators producing reference foot contacts.

Pure numpy, vectorised over a batch of ``n`` environments. Leg order is FR, FL, RR, RL and
the oscillator state has shape ``(n, 4, 2)`` holding ``(x, y)`` per leg.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

LEG_NAMES = ("FR", "FL", "RR", "RL")
DEFAULT_LOOKAHEADS = (0, 1, 2, 10, 50)
INTEGRATORS = ("exponential", "euler")
_MAX_EXPONENT = 60.0  # |b y| clipped: exp(60) ~ 1e26 saturates the switch without overflow

Command = tuple[ArrayLike, ArrayLike, ArrayLike]
"""(frequency_hz, duty_factor, phase_offsets_rad) for one control step."""
_Validated = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.complex128]]


def _check_duty(duty: ArrayLike) -> NDArray[np.float64]:
    duty = np.array(duty, dtype=np.float64)
    if not np.all((duty > 0.0) & (duty < 1.0)):
        raise ValueError(f"duty factor must lie in the open interval (0, 1), got {duty}")
    return duty


@dataclass(frozen=True)
class CPGConfig:
    """Hopf-oscillator parameters (paper eq. (3), coupling eq. (4)); defaults are the paper's.

    Per leg, with phase ``atan2(y, x)`` and ``r^2 = x^2 + y^2``::

        dx = alpha (mu^2 - r^2) x + w y,   dy = alpha (mu^2 - r^2) y - w x
        w  = pi / (beta T (exp(-b y) + 1)) + pi / ((1 - beta) T (exp(b y) + 1))
        d(state_i) += coupling * sum_{j != i} R(phi_i - phi_j) state_j

    The paper's gamma = 50 is unused (as in its code); ``w`` replaces it. The phase runs
    clockwise (decreasing); ``y > 0`` is stance and moves at pi / (beta T), so the stance
    fraction is beta. Locked, the coupling adds ``3 * coupling`` to the radial growth, so the
    limit-cycle radius is sqrt(mu^2 + 3 coupling / alpha) (~1.14), not mu.

    Integration: ``integration_substeps`` substeps per control step. ``integrator="euler"``
    with one substep is the paper's scheme. Euler inflates the radius by sqrt(1 + (w dt)^2)
    per step and the amplitude term pulls it back radially, so each step turns by asin(w dt)
    instead of w dt: the paper's CPG runs fast by ~(w dt)^2 / 6, +1.7 % at 2 Hz and +4.1 %
    at 3 Hz (eight Euler substeps bring that under 0.06 %). The default "exponential"
    integrator turns each oscillator exactly by exp(-i w h) and takes the amplitude and
    coupling terms by Euler (a split step): at duty 0.5, where w is constant, the frequency
    is exact whatever the step, so two substeps do what eight Euler substeps do, 4x cheaper.
    """

    alpha: float = 10.0
    mu: float = 1.0
    b: float = 50.0
    coupling: float = 1.0
    control_dt_s: float = 0.025
    integration_substeps: int = 4
    integrator: str = "exponential"
    gait_transition_s: float = 1.0
    """Time ``CentralPatternGenerator`` takes to move an offset by pi on a gait change."""

    def __post_init__(self) -> None:
        if self.integration_substeps < 1:
            raise ValueError("integration_substeps must be >= 1")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"unknown integrator {self.integrator!r}; valid: {INTEGRATORS}")
        if not (self.control_dt_s > 0.0 and self.gait_transition_s > 0.0):
            raise ValueError("control_dt_s and gait_transition_s must be > 0")


@dataclass(frozen=True)
class Gait:
    """A gait as data: per-leg phase offsets (FR, FL, RR, RL) and a default duty factor.

    Locked, ``phase_i - phase_j = phi_i - phi_j``; the phase decreases in time, so a larger
    offset lags: leg i's stance starts ``(phi_i - phi_j) / (2 pi)`` of a cycle after leg j's
    (exactly so at duty factor 0.5).
    """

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


def _command(
    n: int, frequency_hz: ArrayLike, duty_factor: ArrayLike, phase_offsets_rad: ArrayLike
) -> _Validated:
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
    return state[..., 0] + 1j * state[..., 1]


def _to_real(z: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.stack([z.real, z.imag], axis=-1)


def _advance(z: NDArray[np.complex128], command: _Validated, config: CPGConfig
             ) -> NDArray[np.complex128]:
    """One control step on z = x + i y, where R(theta) acts as multiplication by e^{i theta}."""
    freq, duty, rotor = command
    h = config.control_dt_s / config.integration_substeps
    stance, swing = np.pi * freq / duty, np.pi * freq / (1.0 - duty)
    unrotate = np.conj(rotor)
    exponential = config.integrator == "exponential"
    for _ in range(config.integration_substeps):
        e = np.exp(-np.clip(config.b * z.imag, -_MAX_EXPONENT, _MAX_EXPONENT))
        w = (stance + swing * e) / (1.0 + e)  # = stance / (e + 1) + swing / (1 / e + 1)
        growth = config.alpha * (config.mu**2 - (z.real * z.real + z.imag * z.imag))
        # sum_{j != i} R(phi_i - phi_j) z_j = e^{i phi_i} sum_j e^{-i phi_j} z_j - z_i
        pooled = np.sum(z * unrotate, axis=1, keepdims=True)
        coupling = config.coupling * (rotor * pooled - z)
        if exponential:  # split step: Euler for amplitude and coupling, exact rotation
            z = (z + h * (growth * z + coupling)) * np.exp(-1j * w * h)
        else:
            z = z + h * ((growth - 1j * w) * z + coupling)
    return z


def _trajectory(z: NDArray[np.complex128], command: _Validated, steps: int, config: CPGConfig,
                schedule: Callable[[int], Command] | None = None
                ) -> Iterator[NDArray[np.complex128]]:
    """Yield z after 0, 1, ..., ``steps`` steps; step k >= 1 uses ``schedule(k)`` if given."""
    yield z
    for k in range(steps):
        if schedule is not None and k >= 1:
            command = _command(z.shape[0], *schedule(k))
        z = _advance(z, command, config)
        yield z


def cpg_step(
    state: ArrayLike,
    frequency_hz: ArrayLike,
    duty_factor: ArrayLike,
    phase_offsets_rad: ArrayLike,
    config: CPGConfig = CPGConfig(),
) -> NDArray[np.float64]:
    """Advance ``state`` (n, 4, 2) by one control step; returns a new array.

    ``frequency_hz`` and ``duty_factor`` are scalars or shape (n,); ``phase_offsets_rad`` is
    (4,) or (n, 4). Moving offsets abruptly by pi can leave the state on an unstable
    equilibrium of the coupling; ``CentralPatternGenerator`` ramps them instead.
    """
    z = _to_complex(state)
    command = _command(z.shape[0], frequency_hz, duty_factor, phase_offsets_rad)
    return _to_real(_advance(z, command, config))


def advance_oscillators(
    z: NDArray[np.complex128],
    frequency_hz: ArrayLike,
    duty_factor: ArrayLike,
    phase_offsets_rad: ArrayLike,
    config: CPGConfig = CPGConfig(),
) -> NDArray[np.complex128]:
    """`cpg_step` on the complex state z = x + i y, shape (n, 4); returns a new array."""
    command = _command(z.shape[0], frequency_hz, duty_factor, phase_offsets_rad)
    return _advance(np.asarray(z, np.complex128), command, config)


def advance_rotated(
    z: NDArray[np.complex128],
    frequency_hz: NDArray[np.float64],
    duty_factor: NDArray[np.float64],
    rotors: NDArray[np.complex128],
    config: CPGConfig = CPGConfig(),
) -> NDArray[np.complex128]:
    """`advance_oscillators` with the phase offsets as rotors exp(i phi) (n, 4) and valid
    (n,) commands (a batch's, from `Command`s), unchecked: the same numbers, for a batch
    that steps every control step and changes its offsets rarely."""
    return _advance(z, (frequency_hz[:, None], duty_factor[:, None], rotors), config)


def _contacts(z: NDArray[np.complex128]) -> NDArray[np.float64]:
    # atan2(y, x) > 0  <=>  y > 0, or y == 0 with x < 0 (phase pi).
    stance = (z.imag > 0.0) | ((z.imag == 0.0) & (z.real < 0.0))
    return np.where(stance, 1.0, -1.0)


def contacts_from_state(state: ArrayLike) -> NDArray[np.float64]:
    """Reference contacts (n, 4): +1.0 (stance) where atan2(y, x) > 0, else -1.0 (swing)."""
    return _contacts(_to_complex(state))


def _check_lookaheads(lookaheads: Sequence[int]) -> list[int]:
    steps = [int(k) for k in lookaheads]
    if not steps or min(steps) < 0:
        raise ValueError("lookaheads must be a non-empty sequence of integers >= 0")
    return steps


def reference_contacts(
    state: ArrayLike,
    frequency_hz: ArrayLike,
    duty_factor: ArrayLike,
    phase_offsets_rad: ArrayLike,
    lookaheads: Sequence[int] = DEFAULT_LOOKAHEADS,
    config: CPGConfig = CPGConfig(),
    schedule: Callable[[int], Command] | None = None,
) -> NDArray[np.float64]:
    """Contacts (n, len(lookaheads), 4) of a copy of ``state`` rolled ``lookaheads[i]`` steps.

    Row 0 of the default look-aheads is the current state. The step from t to t+1 uses the
    given command; step k (t+k to t+k+1, k >= 1) uses ``schedule(k)`` when given, else the
    same command. One rollout to ``max(lookaheads)``; ``state`` is not modified.
    """
    steps = _check_lookaheads(lookaheads)
    z = _to_complex(state)
    command = _command(z.shape[0], frequency_hz, duty_factor, phase_offsets_rad)
    out = np.empty((z.shape[0], len(steps), 4))
    rows = np.asarray(steps)
    for k, zk in enumerate(_trajectory(z, command, max(steps), config, schedule)):
        if k in steps:
            out[:, rows == k] = _contacts(zk)[:, None]
    return out


def _wrap(angle: NDArray[np.float64]) -> NDArray[np.float64]:
    """Wrap to (-pi, pi]."""
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


class CentralPatternGenerator:
    """Stateful batch of ``num_envs`` CPGs with smooth gait changes and cached look-aheads.

    A gait change moves each leg's offset toward the new one the shorter way, at most pi per
    ``config.gait_transition_s``, so the oscillators track a moving phase-locked state
    instead of starting on the unstable one that a jump (e.g. trot -> pace) lands on.
    ``reference_contacts`` keeps its rollout; while the command stays the same, ``step``
    reuses it and extends it by one step, so each control step costs about one step.
    """

    def __init__(self, num_envs: int, gait: str | Gait = "trot", config: CPGConfig = CPGConfig(),
                 frequency_hz: float = 2.0, random_initial_state: bool = False) -> None:
        self.num_envs = int(num_envs)
        self.config = config
        self.random_initial_state = random_initial_state
        self.gait = get_gait(gait) if isinstance(gait, str) else gait
        command = _command(self.num_envs, frequency_hz, self.gait.duty_factor,
                           self.gait.phase_offsets_rad)
        self.frequency_hz, self.duty_factor = command[0][:, 0], command[1][:, 0]
        self._target = np.asarray(self.gait.phase_offsets_rad, dtype=np.float64)
        self._offsets = np.tile(self._target, (self.num_envs, 1))
        self._z = np.zeros((self.num_envs, 4), dtype=np.complex128)
        self._future: list[NDArray[np.complex128]] = []  # z_t, z_t+1, ... under _future_command
        self._future_command: _Validated | None = None
        self.reset(np.random.default_rng(0))

    @property
    def state(self) -> NDArray[np.float64]:
        """A copy of the oscillator state, shape (num_envs, 4, 2)."""
        return _to_real(self._z)

    def set_state(self, state: ArrayLike) -> None:
        z = _to_complex(state)
        if z.shape[0] != self.num_envs or not np.all(np.isfinite(z)):
            raise ValueError(f"state must be finite with shape ({self.num_envs}, 4, 2)")
        self._z, self._future = z, []

    @property
    def phase_offsets_rad(self) -> NDArray[np.float64]:
        """The offsets in use (num_envs, 4); mid-transition they differ from the gait's."""
        return self._offsets.copy()

    def reset(self, rng: np.random.Generator, env_ids: ArrayLike | None = None) -> None:
        """Re-initialise ``env_ids`` (all by default): leg 0 at a uniform phase in (-pi, pi),
        the others by the gait's offsets, radius mu; with ``random_initial_state`` every
        (x, y) uniform in [-1, 1]^2 instead. These envs' offsets jump to the gait's."""
        ids = np.arange(self.num_envs) if env_ids is None else np.asarray(env_ids, dtype=int)
        self._offsets[ids] = self._target
        self._z, self._future = self._z.copy(), []
        if self.random_initial_state:
            xy = rng.uniform(-1.0, 1.0, size=(ids.size, 4, 2))
            self._z[ids] = xy[..., 0] + 1j * xy[..., 1]
        else:
            phase = rng.uniform(-np.pi, np.pi, size=(ids.size, 1)) + self._target - self._target[0]
            self._z[ids] = self.config.mu * np.exp(1j * phase)

    def _ramped_offsets(self, steps: int, target: NDArray[np.float64] | None = None
                        ) -> NDArray[np.float64]:
        """Offsets after ``steps`` more rate-limited moves toward ``target`` (default: the
        gait's), snapping onto it once within reach."""
        target = self._target if target is None else target
        max_move = np.pi * self.config.control_dt_s / self.config.gait_transition_s * steps
        gap = _wrap(target - self._offsets)
        return np.where(np.abs(gap) <= max_move, target, self._offsets + np.sign(gap) * max_move)

    def _settled(self) -> bool:
        return bool(np.all(self._offsets == self._target))

    def step(self, frequency_hz: ArrayLike, duty_factor: ArrayLike | None = None,
             gait: str | Gait | None = None) -> NDArray[np.float64]:
        """Advance one control step; returns the new contacts (num_envs, 4).

        ``duty_factor=None`` uses the (new) gait's default; ``gait=None`` keeps the gait.
        """
        new_gait = self.gait if gait is None else get_gait(gait) if isinstance(gait, str) else gait
        duty = new_gait.duty_factor if duty_factor is None else duty_factor
        target = np.asarray(new_gait.phase_offsets_rad, dtype=np.float64)
        offsets = self._ramped_offsets(1, target)
        command = _command(self.num_envs, frequency_hz, duty, offsets)
        self.gait, self._target, self._offsets = new_gait, target, offsets
        if len(self._future) > 1 and _same(command, self._future_command):
            self._future.append(_advance(self._future[-1], command, self.config))
            self._future.pop(0)
            self._z = self._future[0]
        else:
            self._z, self._future = _advance(self._z, command, self.config), []
        self.frequency_hz, self.duty_factor = command[0][:, 0], command[1][:, 0]
        return _contacts(self._z)

    def contacts(self) -> NDArray[np.float64]:
        """Current reference contacts (num_envs, 4) of +1.0 / -1.0."""
        return _contacts(self._z)

    def reference_contacts(self, lookaheads: Sequence[int] = DEFAULT_LOOKAHEADS,
                           schedule: Callable[[int], Command] | None = None
                           ) -> NDArray[np.float64]:
        """Look-ahead contacts (num_envs, len(lookaheads), 4) as in ``reference_contacts``,
        assuming the last command and any offset ramp in progress continue; a ``schedule``
        overrides steps k >= 1."""
        steps = _check_lookaheads(lookaheads)
        if schedule is None and not self._settled():
            def schedule(k: int) -> Command:
                return self.frequency_hz, self.duty_factor, self._ramped_offsets(k + 1)
        if schedule is not None:
            return reference_contacts(self.state, self.frequency_hz, self.duty_factor,
                                      self._ramped_offsets(1), steps, self.config, schedule)
        command = _command(self.num_envs, self.frequency_hz, self.duty_factor, self._offsets)
        if len(self._future) <= max(steps) or not _same(command, self._future_command):
            self._future = list(_trajectory(self._z, command, max(steps), self.config))
            self._future_command = command
        return np.stack([_contacts(self._future[k]) for k in steps], axis=1)


def _same(a: _Validated, b: _Validated | None) -> bool:
    return b is not None and all(np.array_equal(u, v) for u, v in zip(a, b, strict=True))
