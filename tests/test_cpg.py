"""Tests for the coupled Hopf-oscillator CPG (loco_suite.tasks.cpg)."""

import numpy as np
import pytest

from loco_suite.tasks.cpg import (
    DEFAULT_LOOKAHEADS,
    GAITS,
    INTEGRATORS,
    CentralPatternGenerator,
    CPGConfig,
    advance_oscillators,
    advance_rotated,
    contacts_from_state,
    cpg_step,
    get_gait,
    reference_contacts,
)

DT = 0.025
FREQUENCIES = np.array([1.5, 2.0, 2.5, 3.0])
TROT = np.array(GAITS["trot"].phase_offsets_rad)
PACE = np.array(GAITS["pace"].phase_offsets_rad)


def run(cpg: CentralPatternGenerator, frequency_hz, steps: int, **kwargs) -> np.ndarray:
    """Contacts (steps, n, 4) of ``steps`` control steps."""
    return np.array([cpg.step(frequency_hz, **kwargs) for _ in range(steps)])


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
    cpg = CentralPatternGenerator(4, "trot", frequency_hz=FREQUENCIES)
    cpg.reset(np.random.default_rng(0))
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
    paper_scheme = CPGConfig(integration_substeps=1, integrator="euler")
    cpg = CentralPatternGenerator(4, "trot", paper_scheme, FREQUENCIES)
    run(cpg, FREQUENCIES, 80)
    error = onset_frequency(run(cpg, FREQUENCIES, 800)) / FREQUENCIES[:, None] - 1.0
    w_dt = 2.0 * np.pi * FREQUENCIES * DT
    predicted = np.arcsin(w_dt) / w_dt - 1.0  # 0.95 %, 1.7 %, 2.8 %, 4.1 %
    np.testing.assert_allclose(error, np.broadcast_to(predicted[:, None], (4, 4)), atol=0.003)
    assert error[1:].min() > 0.015


def test_duty_factor_sets_stance_fraction():
    cpg = CentralPatternGenerator(4, "trot", frequency_hz=FREQUENCIES)
    run(cpg, FREQUENCIES, 80, duty_factor=0.7)
    contacts = run(cpg, FREQUENCIES, 800, duty_factor=0.7)
    # The coupled oscillators themselves (not the integrator: 8 Euler substeps give 0.681)
    # sit at ~0.68 at 1.5 Hz, where the coupling lags the faster swing half most.
    np.testing.assert_allclose((contacts > 0).mean(axis=0), 0.7, atol=0.025)
    np.testing.assert_array_equal(contacts[..., 0], contacts[..., 3])  # diagonals together
    np.testing.assert_array_equal(contacts[..., 1], contacts[..., 2])


@pytest.mark.parametrize("seed", range(5))
def test_converges_from_random_state_within_2_s(seed):
    cpg = CentralPatternGenerator(1, "trot", random_initial_state=True)
    cpg.reset(np.random.default_rng(seed))
    assert np.abs(cpg.state).max() <= 1.0
    run(cpg, 2.0, 80)
    assert trot_relation_holds(run(cpg, 2.0, 40)).all()


def test_convergence_statistics_from_random_states():
    """Coupling strength 1 converges at rate ~4 / s; starts near the unstable split take
    longer: over 1000 random states ~92 % lock within 2 s, all within 4 s."""
    cpg = CentralPatternGenerator(1000, "trot", random_initial_state=True)
    cpg.reset(np.random.default_rng(0))
    run(cpg, 2.0, 80)
    assert np.mean(phase_error(cpg.state, TROT) < 0.02) > 0.9
    run(cpg, 2.0, 80)
    assert phase_error(cpg.state, TROT).max() < 0.02


def test_offset_sign_convention_walk_lags():
    """Larger offsets lag: walk onsets RL, FL, RR, FR a quarter cycle apart."""
    cpg = CentralPatternGenerator(1, "walk", frequency_hz=2.0)
    contacts = run(cpg, 2.0, 400, duty_factor=0.5)[200:, 0]
    starts = (contacts[1:] > 0) & (contacts[:-1] < 0)
    onsets = [np.flatnonzero(starts[:, leg]) for leg in range(4)]
    first_rl = onsets[3][0]
    lag = [(leg_onsets[leg_onsets >= first_rl][0] - first_rl) * DT * 2.0 for leg_onsets in onsets]
    np.testing.assert_allclose(lag, [0.75, 0.25, 0.5, 0.0], atol=0.03)
    assert phase_error(cpg.state, np.array(GAITS["walk"].phase_offsets_rad))[0] < 1e-3


def test_lookahead_rows_equal_stepped_copies():
    cpg = CentralPatternGenerator(3, "trot")
    cpg.reset(np.random.default_rng(1))
    state = cpg.state
    freq, duty = np.array([1.5, 2.2, 3.0]), np.array([0.5, 0.6, 0.7])
    rows = reference_contacts(state, freq, duty, TROT)
    assert rows.shape == (3, 5, 4)
    np.testing.assert_array_equal(cpg.state, state)  # input untouched
    copy = state.copy()
    for k in range(51):
        if k in (0, 1, 2, 10, 50):
            np.testing.assert_array_equal(rows[:, (0, 1, 2, 10, 50).index(k)],
                                          contacts_from_state(copy))
        copy = cpg_step(copy, freq, duty, TROT)


def test_schedule_shapes_future_rows():
    state = CentralPatternGenerator(2, "trot").state

    def schedule(k):
        return 3.0, 0.5, TROT if k < 5 else PACE

    plain = reference_contacts(state, 1.5, 0.5, TROT)
    scheduled = reference_contacts(state, 1.5, 0.5, TROT, schedule=schedule)
    np.testing.assert_array_equal(scheduled[:, :2], plain[:, :2])  # steps 0 uses the command
    assert not np.array_equal(scheduled[:, 3:], plain[:, 3:])
    copy = cpg_step(state, 1.5, 0.5, TROT)
    for k in range(1, 50):
        copy = cpg_step(copy, *schedule(k))
    np.testing.assert_array_equal(scheduled[:, 4], contacts_from_state(copy))


def test_class_lookahead_cache_matches_pure_function():
    cpg = CentralPatternGenerator(2, "trot", frequency_hz=2.5)
    cached = CentralPatternGenerator(2, "trot", frequency_hz=2.5)
    for step in range(60):
        frequency = 2.5 if step < 30 else 2.0
        cpg.step(frequency)
        cached.step(frequency)
        rows = cached.reference_contacts()
        np.testing.assert_allclose(cached.state, cpg.state, atol=1e-12)
        np.testing.assert_array_equal(rows, reference_contacts(cpg.state, frequency, 0.5, TROT))
    command = np.array([2.7, 2.7])
    cached.step(command)
    cached.reference_contacts()
    command[:] = 3.0  # edited in place: the cache must notice
    cached.step(command)
    expected = cpg_step(cpg_step(cpg.state, 2.7, 0.5, TROT), 3.0, 0.5, TROT)
    np.testing.assert_allclose(cached.state, expected, atol=1e-12)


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
    np.testing.assert_allclose(batch, np.concatenate(single), atol=1e-12)


def test_frequency_switch_is_continuous():
    cpg = CentralPatternGenerator(1, "trot", frequency_hz=2.0)
    run(cpg, 2.0, 80)
    states = [cpg.state]
    for step in range(160):
        cpg.step(2.0 if step < 40 else 3.0)
        states.append(cpg.state)
    states = np.array(states)[:, 0]
    theta = np.unwrap(np.arctan2(states[..., 1], states[..., 0]), axis=0)
    turn = -np.diff(theta, axis=0)
    assert turn.min() > 0.0
    assert turn.max() < 2.0 * np.pi * 3.0 * DT * 1.02
    assert np.linalg.norm(np.diff(states, axis=0), axis=-1).max() < 0.6
    np.testing.assert_allclose(turn[-40:], 2.0 * np.pi * 3.0 * DT, rtol=0.01)


def test_trot_to_pace_converges_within_2_s():
    cpg = CentralPatternGenerator(4, "trot", frequency_hz=FREQUENCIES)
    run(cpg, FREQUENCIES, 80)
    before = cpg.state
    cpg.step(FREQUENCIES, gait="pace")
    assert np.linalg.norm(cpg.state - before, axis=-1).max() < 0.6
    run(cpg, FREQUENCIES, 79)
    np.testing.assert_array_equal(cpg.phase_offsets_rad, np.tile(PACE, (4, 1)))
    assert phase_error(cpg.state, PACE).max() < 0.02
    contacts = run(cpg, FREQUENCIES, 40)
    np.testing.assert_array_equal(contacts[..., 0], contacts[..., 2])  # FR & RR
    np.testing.assert_array_equal(contacts[..., 1], contacts[..., 3])  # FL & RL
    np.testing.assert_array_equal(contacts[..., 0], -contacts[..., 1])


def test_abrupt_offset_jump_sits_on_unstable_equilibrium():
    """Why the class ramps: jumping trot -> pace leaves the pairs exactly pi off."""
    state = CentralPatternGenerator(1, "trot").state
    for _ in range(80):
        state = cpg_step(state, 2.0, 0.5, PACE)
    assert phase_error(state, PACE)[0] > 3.0


def test_reset_subset_and_initial_phase():
    cpg = CentralPatternGenerator(4, "trot")
    run(cpg, 2.0, 10)
    before = cpg.state
    cpg.reset(np.random.default_rng(3), env_ids=[1, 2])
    after = cpg.state
    np.testing.assert_array_equal(after[[0, 3]], before[[0, 3]])
    np.testing.assert_allclose(np.linalg.norm(after[[1, 2]], axis=-1), 1.0)
    assert phase_error(after[[1, 2]], TROT).max() < 1e-9


def test_contacts_sign():
    state = np.array([[[1.0, 0.1], [1.0, -0.1], [-1.0, 0.0], [1.0, 0.0]]])
    np.testing.assert_array_equal(contacts_from_state(state), [[1.0, -1.0, 1.0, -1.0]])


def test_no_overflow_for_large_states():
    with np.errstate(all="raise"):
        cpg_step(np.full((1, 4, 2), 3.0), 2.0, 0.5, TROT)


@pytest.mark.parametrize("frequency", [0.0, -1.0, np.nan, np.inf])
def test_invalid_frequency(frequency):
    with pytest.raises(ValueError, match=r"\(0, inf\)"):
        cpg_step(np.ones((1, 4, 2)), frequency, 0.5, TROT)
    with pytest.raises(ValueError, match=r"\(0, inf\)"):
        CentralPatternGenerator(1).step(frequency)


@pytest.mark.parametrize("duty", [0.0, 1.0, 1.5, -0.2, np.nan])
def test_invalid_duty_factor(duty):
    with pytest.raises(ValueError, match=r"\(0, 1\)"):
        cpg_step(np.ones((1, 4, 2)), 2.0, duty, TROT)
    cpg = CentralPatternGenerator(1)
    with pytest.raises(ValueError, match=r"\(0, 1\)"):
        cpg.step(2.0, duty, gait="pace")
    assert cpg.gait.name == "trot"  # a rejected call changes nothing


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
        reference_contacts(np.ones((1, 4, 2)), 2.0, 0.5, TROT, lookaheads=(-1,))


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_numpy_step_equals_the_tasks_scalar_step(integrator):
    """`cpg_step` (numpy, batched) and `reference.advance_single` (the task's scalar path)
    integrate alike for either integrator, at any frequency, duty and offsets."""
    from loco_suite.tasks.reference import advance_single

    config = CPGConfig(integrator=integrator)
    rng = np.random.default_rng(3)
    for _ in range(20):
        offsets = rng.uniform(-np.pi, np.pi, 4)
        frequency, duty = rng.uniform(1.0, 3.0), rng.uniform(0.3, 0.8)
        z = [complex(*rng.normal(size=2)) for _ in range(4)]
        scalar = advance_single(z, frequency, duty, list(offsets), config)
        state = np.array([[[v.real, v.imag] for v in z]])
        batched = cpg_step(state, frequency, duty, offsets, config)[0]
        np.testing.assert_allclose(batched, [[v.real, v.imag] for v in scalar], atol=1e-14)


def test_advance_with_rotors_equals_advance_oscillators_bit_for_bit():
    """The batch's unchecked step, offsets given as rotors, is the checked one's arithmetic."""
    rng = np.random.default_rng(4)
    z = rng.normal(size=(5, 4)) + 1j * rng.normal(size=(5, 4))
    frequency, duty = rng.uniform(1.5, 3.0, 5), rng.uniform(0.4, 0.7, 5)
    offsets = rng.uniform(-np.pi, np.pi, (5, 4))
    for integrator in INTEGRATORS:
        config = CPGConfig(integrator=integrator)
        np.testing.assert_array_equal(
            advance_rotated(z, frequency, duty, np.exp(1j * offsets), config),
            advance_oscillators(z, frequency, duty, offsets, config))


def test_reference_batch_follows_each_buffer_through_a_gait_change():
    from loco_suite.tasks.reference import ReferenceBatch, ReferenceBuffer

    buffers = [ReferenceBuffer(DEFAULT_LOOKAHEADS) for _ in range(3)]
    for phase, buffer in zip((0.3, -1.0, 2.0), buffers, strict=True):
        buffer.reset(phase, lambda k: (2.0, 0.5, "trot"))
    batch = ReferenceBatch(3, DEFAULT_LOOKAHEADS)
    for index, buffer in enumerate(buffers):
        batch.load(index, buffer)
    commands = [(2.0, 0.5, "pace"), (2.5, 0.6, "trot"), (1.5, 0.5, "bound")]
    for _ in range(120):  # 3 s: the pace and bound offsets ramp in over 1 s
        for buffer, command in zip(buffers, commands, strict=True):
            buffer.step(lambda k, c=command: c)
        batch.step(np.array([c[0] for c in commands]), np.array([c[1] for c in commands]),
                   np.array([get_gait(c[2]).phase_offsets_rad for c in commands]))
        np.testing.assert_array_equal(batch.reference_contacts(),
                                      [b.reference_contacts() for b in buffers])
