"""Tests for the coupled Hopf-oscillator CPG (loco_suite.tasks.cpg, .reference, ._hopf)."""

import cmath
import math

import numpy as np
import pytest

from loco_suite.tasks.cpg import (
    DEFAULT_LOOKAHEADS,
    GAITS,
    INTEGRATORS,
    CPGConfig,
    contacts_from_state,
    cpg_step,
    get_gait,
    initial_state,
)
from loco_suite.tasks.reference import ReferenceBuffer

DT = 0.025
FREQUENCIES = np.array([1.5, 2.0, 2.5, 3.0])
TROT = np.array(GAITS["trot"].phase_offsets_rad)
PACE = np.array(GAITS["pace"].phase_offsets_rad)


def oscillators(n: int, gait: str = "trot", config: CPGConfig = CPGConfig(),
                rng: np.random.Generator | None = None, random_state: bool = False
                ) -> ReferenceBuffer:
    """n CPGs without look-ahead (lookaheads (0,): the buffer's horizon end is now), each
    phase-locked at a uniform phase, or at uniform (x, y) in [-1, 1]^2 with `random_state`."""
    rng = np.random.default_rng(0) if rng is None else rng
    cpg = ReferenceBuffer(n, (0,), config)
    for i in range(n):
        state = rng.uniform(-1.0, 1.0, (4, 2)) if random_state else None
        cpg.reset(i, rng.uniform(-np.pi, np.pi), lambda k: (2.0, 0.5, gait), state)
    return cpg


def run(cpg: ReferenceBuffer, frequency_hz, steps: int, duty_factor=None,
        gait: str = "trot") -> np.ndarray:
    """Contacts (steps, n, 4) of ``steps`` control steps at the given command."""
    n = cpg.num_envs
    frequency = np.broadcast_to(np.asarray(frequency_hz, np.float64), (n,)).copy()
    duty = np.full(n, GAITS[gait].duty_factor if duty_factor is None else duty_factor)
    offsets = np.tile(GAITS[gait].phase_offsets_rad, (n, 1))
    out = []
    for _ in range(steps):
        cpg.step(frequency, duty, offsets)
        out.append(cpg.reference_contacts()[:, 0])
    return np.array(out)


def onset_frequency(contacts: np.ndarray) -> np.ndarray:
    """Stance onsets per second (n, 4), from the first to the last onset in ``contacts``."""
    onsets = (contacts[1:] > 0) & (contacts[:-1] < 0)
    out = np.empty(contacts.shape[1:])
    for env, leg in np.ndindex(out.shape):
        steps = np.flatnonzero(onsets[:, env, leg])
        out[env, leg] = (steps.size - 1) / ((steps[-1] - steps[0]) * DT)
    return out


def phase_error(state: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Per env, the largest |(theta_i - theta_0) - (phi_i - phi_0)|, wrapped, in rad."""
    theta = np.arctan2(state[..., 1], state[..., 0])
    diff = theta - theta[:, :1] - (offsets - offsets[0])
    return np.abs(np.angle(np.exp(1j * diff))).max(axis=1)


def trot_relation_holds(contacts: np.ndarray) -> np.ndarray:
    """Per env, whether FR == RL, FL == RR and FR == -FL at every step."""
    fr, fl, rr, rl = np.moveaxis(contacts, -1, 0)
    return np.all((fr == rl) & (fl == rr) & (fr == -fl), axis=0)


@pytest.fixture(scope="module")
def trot_run() -> np.ndarray:
    """20 s of trot at 1.5, 2.0, 2.5, 3.0 Hz (one env each) after 2 s of settling."""
    cpg = oscillators(4)
    run(cpg, FREQUENCIES, 80)
    return run(cpg, FREQUENCIES, 800)


def test_stance_frequency_within_1_percent(trot_run):
    error = onset_frequency(trot_run) / FREQUENCIES[:, None] - 1.0
    assert np.abs(error).max() < 0.01


def test_stance_fraction_half(trot_run):
    np.testing.assert_allclose((trot_run > 0).mean(axis=0), 0.5, atol=0.02)


def test_trot_diagonals_in_phase_laterals_anti_phase(trot_run):
    assert trot_relation_holds(trot_run).all()


def test_paper_single_euler_step_runs_fast_by_asin():
    """One Euler step per control step turns by asin(w dt), not w dt (w = 2 pi f at duty 0.5)."""
    cpg = oscillators(4, config=CPGConfig(integration_substeps=1, integrator="euler"))
    run(cpg, FREQUENCIES, 80)
    error = onset_frequency(run(cpg, FREQUENCIES, 800)) / FREQUENCIES[:, None] - 1.0
    w_dt = 2.0 * np.pi * FREQUENCIES * DT
    predicted = np.arcsin(w_dt) / w_dt - 1.0  # 0.95 %, 1.7 %, 2.8 %, 4.1 %
    np.testing.assert_allclose(error, np.broadcast_to(predicted[:, None], (4, 4)), atol=0.003)
    assert error[1:].min() > 0.015


def test_duty_factor_sets_stance_fraction():
    cpg = oscillators(4)
    run(cpg, FREQUENCIES, 80, duty_factor=0.7)
    contacts = run(cpg, FREQUENCIES, 800, duty_factor=0.7)
    # The coupled oscillators themselves (not the integrator: 8 Euler substeps give 0.681)
    # sit at ~0.68 at 1.5 Hz, where the coupling lags the faster swing half most.
    np.testing.assert_allclose((contacts > 0).mean(axis=0), 0.7, atol=0.025)
    np.testing.assert_array_equal(contacts[..., 0], contacts[..., 3])  # diagonals together
    np.testing.assert_array_equal(contacts[..., 1], contacts[..., 2])


@pytest.mark.parametrize("seed", range(5))
def test_converges_from_random_state_within_2_s(seed):
    cpg = oscillators(1, rng=np.random.default_rng(seed), random_state=True)
    assert np.abs(cpg.horizon_state).max() <= 1.0
    run(cpg, 2.0, 80)
    assert trot_relation_holds(run(cpg, 2.0, 40)).all()


def test_convergence_statistics_from_random_states():
    """Coupling strength 1 converges at rate ~4 / s; starts near the unstable split take
    longer: over 1000 random states ~92 % lock within 2 s, all within 4 s."""
    cpg = oscillators(1000, random_state=True)
    run(cpg, 2.0, 80)
    assert np.mean(phase_error(cpg.horizon_state, TROT) < 0.02) > 0.9
    run(cpg, 2.0, 80)
    assert phase_error(cpg.horizon_state, TROT).max() < 0.02


def test_offset_sign_convention_walk_lags():
    """Larger offsets lag: walk onsets RL, FL, RR, FR a quarter cycle apart."""
    cpg = oscillators(1, "walk")
    contacts = run(cpg, 2.0, 400, duty_factor=0.5, gait="walk")[200:, 0]
    starts = (contacts[1:] > 0) & (contacts[:-1] < 0)
    onsets = [np.flatnonzero(starts[:, leg]) for leg in range(4)]
    first_rl = onsets[3][0]
    lag = [(leg_onsets[leg_onsets >= first_rl][0] - first_rl) * DT * 2.0 for leg_onsets in onsets]
    np.testing.assert_allclose(lag, [0.75, 0.25, 0.5, 0.0], atol=0.03)
    walk = np.array(GAITS["walk"].phase_offsets_rad)
    assert phase_error(cpg.horizon_state, walk)[0] < 1e-3


def test_lookahead_rows_equal_stepped_copies():
    """After a reset, row k of the look-aheads is the state stepped k times (constant
    command), the look-ahead's command schedule applied step by step."""
    freq, duty = [1.5, 2.2, 3.0], [0.5, 0.6, 0.7]
    buffer = ReferenceBuffer(3, DEFAULT_LOOKAHEADS)
    state = np.empty((3, 4, 2))
    for i, phase in enumerate((0.3, -1.0, 2.0)):
        buffer.reset(i, phase, lambda k, i=i: (freq[i], duty[i], "trot"))
        state[i] = [[z.real, z.imag] for z in initial_state(phase, "trot")]
    rows = buffer.reference_contacts()
    assert rows.shape == (3, 5, 4)
    for k in range(51):
        if k in DEFAULT_LOOKAHEADS:
            np.testing.assert_array_equal(rows[:, DEFAULT_LOOKAHEADS.index(k)],
                                          contacts_from_state(state))
        state = cpg_step(state, freq, duty, TROT)


def test_schedule_shapes_future_rows():
    """A known schedule of commands is reflected in the look-aheads."""
    def schedule(k):
        return (3.0 if k < 5 else 1.5), 0.5, "trot"

    plain, scheduled = ReferenceBuffer(1), ReferenceBuffer(1)
    plain.reset(0, 0.3, lambda k: (3.0, 0.5, "trot"))
    scheduled.reset(0, 0.3, schedule)
    np.testing.assert_array_equal(scheduled.reference_contacts()[:, :3],
                                  plain.reference_contacts()[:, :3])
    assert not np.array_equal(scheduled.reference_contacts()[:, 4],
                              plain.reference_contacts()[:, 4])
    state = np.array([[[z.real, z.imag] for z in initial_state(0.3, "trot")]])
    for k in range(50):
        state = cpg_step(state, schedule(k)[0], 0.5, TROT)
    np.testing.assert_array_equal(scheduled.reference_contacts()[:, 4],
                                  contacts_from_state(state))


def test_rolling_lookahead_equals_stepping_ahead():
    """Row 50 at time t is the contacts a buffer without look-ahead reaches at t + 50 under
    the same schedule, while the command changes (2.5 Hz, then 2.0 Hz)."""
    def frequency(t):
        return 2.5 if t < 60 else 2.0

    ahead = ReferenceBuffer(1, (0, 50))
    ahead.reset(0, 0.3, lambda k: (frequency(k), 0.5, "trot"))
    now = ReferenceBuffer(1, (0,))
    now.reset(0, 0.3, lambda k: (frequency(k), 0.5, "trot"))
    late = []
    for t in range(1, 120):
        ahead.step(np.array([frequency(t + 49)]), np.array([0.5]), TROT[None])
        now.step(np.array([frequency(t - 1)]), np.array([0.5]), TROT[None])
        late.append(ahead.reference_contacts()[0, 1])
        if t > 50:
            np.testing.assert_array_equal(now.reference_contacts()[0, 0], late[t - 51])


def test_batch_equals_single_envs():
    rng = np.random.default_rng(2)
    state = rng.uniform(-1.0, 1.0, size=(3, 4, 2))
    freq, duty = np.array([1.5, 2.0, 3.0]), np.array([0.5, 0.65, 0.4])
    offsets = np.array([GAITS[g].phase_offsets_rad for g in ("trot", "walk", "bound")])
    batch = state
    single = [state[i : i + 1] for i in range(3)]
    for _ in range(100):
        batch = cpg_step(batch, freq, duty, offsets)
        single = [cpg_step(s, freq[i], duty[i], offsets[i]) for i, s in enumerate(single)]
    np.testing.assert_array_equal(batch, np.concatenate(single))


def test_frequency_switch_is_continuous():
    cpg = oscillators(1)
    run(cpg, 2.0, 80)
    states = [cpg.horizon_state]
    for step in range(160):
        run(cpg, 2.0 if step < 40 else 3.0, 1)
        states.append(cpg.horizon_state)
    states = np.array(states)[:, 0]
    theta = np.unwrap(np.arctan2(states[..., 1], states[..., 0]), axis=0)
    turn = -np.diff(theta, axis=0)
    assert turn.min() > 0.0
    assert turn.max() < 2.0 * np.pi * 3.0 * DT * 1.02
    assert np.linalg.norm(np.diff(states, axis=0), axis=-1).max() < 0.6
    np.testing.assert_allclose(turn[-40:], 2.0 * np.pi * 3.0 * DT, rtol=0.01)


def test_trot_to_pace_converges_within_2_s():
    """The offsets ramp in over 1 s; a tie (RR 0 -> pi, RL pi -> 0) moves the shorter way by
    IEEE remainder (round half to even), so RR and RL turn opposite ways: within 0.025 rad of
    pace after 2 s, within 1e-3 after 3 s, the contacts in the pace relation after 4 s."""
    cpg = oscillators(4)
    run(cpg, FREQUENCIES, 80)
    before = cpg.horizon_state
    run(cpg, FREQUENCIES, 1, gait="pace")
    assert np.linalg.norm(cpg.horizon_state - before, axis=-1).max() < 0.6
    run(cpg, FREQUENCIES, 79, gait="pace")
    np.testing.assert_array_equal(cpg.phase_offsets_rad, np.tile(PACE, (4, 1)))
    assert phase_error(cpg.horizon_state, PACE).max() < 0.025
    run(cpg, FREQUENCIES, 40, gait="pace")
    assert phase_error(cpg.horizon_state, PACE).max() < 1e-3  # 3 s
    run(cpg, FREQUENCIES, 40, gait="pace")  # 4 s: within 1e-5 rad
    contacts = run(cpg, FREQUENCIES, 40, gait="pace")
    np.testing.assert_array_equal(contacts[..., 0], contacts[..., 2])  # FR & RR
    np.testing.assert_array_equal(contacts[..., 1], contacts[..., 3])  # FL & RL
    np.testing.assert_array_equal(contacts[..., 0], -contacts[..., 1])


def test_abrupt_offset_jump_sits_on_unstable_equilibrium():
    """Why the buffer ramps: jumping trot -> pace leaves the pairs exactly pi off."""
    state = np.array([[[z.real, z.imag] for z in initial_state(0.0, "trot")]])
    for _ in range(80):
        state = cpg_step(state, 2.0, 0.5, PACE)
    assert phase_error(state, PACE)[0] > 3.0


def test_reset_one_env_and_initial_phase():
    cpg = oscillators(4)
    run(cpg, 2.0, 10)
    before = cpg.horizon_state
    for i in (1, 2):
        cpg.reset(i, 0.7 * i, lambda k: (2.0, 0.5, "trot"))
    after = cpg.horizon_state
    np.testing.assert_array_equal(after[[0, 3]], before[[0, 3]])
    np.testing.assert_allclose(np.linalg.norm(after[[1, 2]], axis=-1), 1.0)
    assert phase_error(after[[1, 2]], TROT).max() < 1e-9
    np.testing.assert_allclose(np.arctan2(after[[1, 2], 0, 1], after[[1, 2], 0, 0]), [0.7, 1.4])


def test_contacts_sign():
    state = np.array([[[1.0, 0.1], [1.0, -0.1], [-1.0, 0.0], [1.0, 0.0]]])
    np.testing.assert_array_equal(contacts_from_state(state), [[1.0, -1.0, 1.0, -1.0]])


def test_no_overflow_for_large_states():
    assert np.isfinite(cpg_step(np.full((1, 4, 2), 3.0), 2.0, 0.5, TROT)).all()


@pytest.mark.parametrize("frequency", [0.0, -1.0, np.nan, np.inf])
def test_invalid_frequency(frequency):
    with pytest.raises(ValueError, match=r"\(0, inf\)"):
        cpg_step(np.ones((1, 4, 2)), frequency, 0.5, TROT)


@pytest.mark.parametrize("duty", [0.0, 1.0, 1.5, -0.2, np.nan])
def test_invalid_duty_factor(duty):
    with pytest.raises(ValueError, match=r"\(0, 1\)"):
        cpg_step(np.ones((1, 4, 2)), 2.0, duty, TROT)


def test_invalid_shapes_and_gait():
    with pytest.raises(ValueError, match="valid gaits"):
        get_gait("gallop")
    with pytest.raises(ValueError, match=r"\(n, 4, 2\)"):
        cpg_step(np.ones((4, 2)), 2.0, 0.5, TROT)
    with pytest.raises(ValueError, match="phase_offsets_rad"):
        cpg_step(np.ones((2, 4, 2)), 2.0, 0.5, np.zeros(3))
    with pytest.raises(ValueError, match="shape"):
        cpg_step(np.ones((2, 4, 2)), [2.0, 2.0, 2.0], 0.5, TROT)
    with pytest.raises(ValueError, match="lookaheads"):
        ReferenceBuffer(1, lookaheads=(-1,))
    with pytest.raises(ValueError, match="target_offsets: expected 4 float64"):
        ReferenceBuffer(1).step(np.array([2.0]), np.array([0.5]), np.zeros((1, 3)))


def _scalar_step(z: list[complex], frequency_hz: float, duty_factor: float,
                 offsets_rad: np.ndarray, config: CPGConfig) -> list[complex]:
    """Paper Eqs. (3)-(4) re-derived in CPython complex arithmetic, one control step."""
    h = config.control_dt_s / config.integration_substeps
    stance = math.pi * frequency_hz / duty_factor
    swing = math.pi * frequency_hz / (1.0 - duty_factor)
    rotors = [cmath.exp(1j * phi) for phi in offsets_rad]
    for _ in range(config.integration_substeps):
        pooled = sum((zj * r.conjugate() for zj, r in zip(z[1:], rotors[1:], strict=True)),
                     z[0] * rotors[0].conjugate())
        new = []
        for zi, rotor in zip(z, rotors, strict=True):
            e = math.exp(-min(max(config.b * zi.imag, -60.0), 60.0))
            w = (stance + swing * e) / (1.0 + e)
            growth = config.alpha * (config.mu**2 - (zi.real * zi.real + zi.imag * zi.imag))
            coupling = config.coupling * (rotor * pooled - zi)
            if config.integrator == "exponential":
                new.append((zi + h * (growth * zi + coupling)) * cmath.exp(complex(0.0, -w * h)))
            else:
                new.append(zi + h * (complex(growth, -w) * zi + coupling))
        z = new
    return z


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_kernel_is_the_equations_bit_for_bit(integrator):
    """The compiled step is Eqs. (3)-(4) as CPython complex arithmetic, to the last bit, for
    either integrator, at any frequency, duty and offsets."""
    config = CPGConfig(integrator=integrator)
    rng = np.random.default_rng(3)
    for _ in range(200):
        offsets = rng.uniform(-np.pi, np.pi, 4)
        frequency, duty = rng.uniform(1.0, 3.0), rng.uniform(0.3, 0.8)
        z = [complex(*rng.normal(size=2)) for _ in range(4)]
        scalar = _scalar_step(z, frequency, duty, offsets, config)
        state = np.array([[[v.real, v.imag] for v in z]])
        np.testing.assert_array_equal(cpg_step(state, frequency, duty, offsets, config)[0],
                                      [[v.real, v.imag] for v in scalar])


def test_batch_buffer_follows_each_single_buffer_through_a_gait_change():
    singles = [ReferenceBuffer(1) for _ in range(3)]
    batch = ReferenceBuffer(3)
    for index, (phase, single) in enumerate(zip((0.3, -1.0, 2.0), singles, strict=True)):
        single.reset(0, phase, lambda k: (2.0, 0.5, "trot"))
        batch.load(index, single)
    commands = [(2.0, 0.5, "pace"), (2.5, 0.6, "trot"), (1.5, 0.5, "bound")]
    for _ in range(120):  # 3 s: the pace and bound offsets ramp in over 1 s
        for single, (frequency, duty, gait) in zip(singles, commands, strict=True):
            single.step(np.array([frequency]), np.array([duty]),
                        np.array([get_gait(gait).phase_offsets_rad]))
        batch.step(np.array([c[0] for c in commands]), np.array([c[1] for c in commands]),
                   np.array([get_gait(c[2]).phase_offsets_rad for c in commands]))
        np.testing.assert_array_equal(batch.reference_contacts(),
                                      np.concatenate([s.reference_contacts() for s in singles]))
    np.testing.assert_array_equal(batch.horizon_state,
                                  np.concatenate([s.horizon_state for s in singles]))
