"""Tests of agents.evaluation.trajectory_metrics on synthetic signals."""

import numpy as np
import pytest

from agents.evaluation.trajectory_metrics import (
    duty_factor,
    fractional_contact,
    gait_frequency_hz,
    hamming_similarity,
    velocity_rmse,
    velocity_stats,
    within_limits,
)

DT = 1.0 / 40.0


def square_wave(freq_hz, duration_s, dt=DT, phase_steps=0, duty=0.5, legs=4):
    steps = round(duration_s / dt)
    period = round(1.0 / (freq_hz * dt))
    k = (np.arange(steps) + phase_steps) % period
    wave = np.where(k >= period * (1.0 - duty), 1.0, -1.0)  # starts in swing
    return np.repeat(wave[:, None], legs, axis=1)


def test_hamming_identical_and_inverted():
    ref = square_wave(2.0, 5.0)
    np.testing.assert_allclose(hamming_similarity(ref, ref), np.ones(4))
    np.testing.assert_allclose(hamming_similarity(ref, -ref), np.zeros(4))
    assert hamming_similarity(ref, ref, axis=None) == 1.0


def test_hamming_partial_and_fractional():
    ref = np.array([[1.0, 1.0], [1.0, -1.0]])
    act = np.array([[1.0, -1.0], [0.0, -1.0]])
    np.testing.assert_allclose(hamming_similarity(ref, act), [0.75, 0.5])
    assert hamming_similarity(ref, act, axis=None) == pytest.approx(0.625)
    with pytest.raises(ValueError):
        hamming_similarity(ref, act[:1])


def test_fractional_contact():
    np.testing.assert_allclose(fractional_contact([0.0, 0.5, 1.0, 0.75]), [-1.0, 0.0, 1.0, 0.5])
    dt, air = 0.025, 0.01
    assert fractional_contact((dt - air) / dt) == pytest.approx((dt - 2 * air) / dt)


def test_gait_frequency_square_wave():
    np.testing.assert_allclose(gait_frequency_hz(square_wave(2.0, 10.0), DT), np.full(4, 2.0))
    # Independent of where the window cuts the cycle.
    shifted = square_wave(2.0, 10.0, phase_steps=10)  # starts in stance
    np.testing.assert_allclose(gait_frequency_hz(shifted, DT), np.full(4, 2.0))
    np.testing.assert_allclose(gait_frequency_hz(square_wave(2.5, 10.0), DT), np.full(4, 2.5))


def test_gait_frequency_degenerate():
    always = np.ones((40, 4))
    np.testing.assert_allclose(gait_frequency_hz(always, DT), np.zeros(4))
    one_onset = np.array([-1.0] * 20 + [1.0] * 20)
    assert gait_frequency_hz(one_onset, DT) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        gait_frequency_hz(always, 0.0)


def test_duty_factor():
    np.testing.assert_allclose(duty_factor(square_wave(2.0, 10.0)), np.full(4, 0.5))
    np.testing.assert_allclose(duty_factor(square_wave(2.0, 10.0, duty=0.75)), np.full(4, 0.75))
    assert duty_factor([1, 1, -1, 1]) == pytest.approx(0.75)


def test_velocity_rmse_and_stats():
    v = np.array([0.5, 0.7, 0.6, 0.6])
    assert velocity_rmse(v, 0.6) == pytest.approx(np.sqrt(0.02 / 4))
    stats = velocity_stats(v, 0.6)
    assert stats.rmse_mps == pytest.approx(np.sqrt(0.005))
    assert stats.mean_mps == pytest.approx(0.6)
    assert stats.std_mps == pytest.approx(np.sqrt(0.005))
    assert stats.bias_mps == pytest.approx(0.0)
    assert velocity_stats(v, 0.5).bias_mps == pytest.approx(0.1)
    assert velocity_rmse(v, v) == 0.0
    with pytest.raises(ValueError):
        velocity_rmse([], 0.6)


def test_within_limits():
    q_range = (np.full(12, -1.0), np.full(12, 1.0))
    q = np.zeros((10, 12))
    qdot = np.zeros((10, 12))
    tau = np.zeros((10, 12))
    ok = within_limits(q, qdot, tau, q_range, 21.0, 33.5)
    assert ok["all_ok"] and ok["q_ok"] and ok["qdot_ok"] and ok["tau_ok"]
    assert ok["q_violation_rad"] == 0.0
    q[3, 5] = -1.2
    qdot[2, 0] = -22.0
    tau[1, 1] = 33.5  # on the bound is within
    bad = within_limits(q, qdot, tau, q_range, 21.0, 33.5)
    assert not bad["all_ok"] and not bad["q_ok"] and not bad["qdot_ok"] and bad["tau_ok"]
    assert bad["q_violation_rad"] == pytest.approx(0.2)
    assert bad["qdot_violation_radps"] == pytest.approx(1.0)
    assert bad["tau_violation_nm"] == 0.0


def test_gait_frequency_ignores_contact_chatter():
    from agents.evaluation.trajectory_metrics import gait_frequency_hz

    dt = 0.025
    t = np.arange(400) * dt
    square = np.where(np.sin(2 * np.pi * 2.0 * t) > 0, 1.0, -1.0)
    chattered = square.copy()
    chattered[5::20] *= -1  # one-step blips inside each phase
    assert gait_frequency_hz(chattered, dt) > 3.0  # raw: blips count as onsets
    assert gait_frequency_hz(chattered, dt, min_run_steps=3) == pytest.approx(2.0, rel=0.01)
