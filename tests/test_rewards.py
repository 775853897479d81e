"""Tests of loco_suite.tasks.rewards against hand-computed values."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from loco_suite.tasks.rewards import (
    RewardConfig,
    clearance_points,
    clearance_reward,
    contact_reward,
    energy_reward,
    heading_reward,
    reward_terms,
    stability_reward,
    tilt_components,
    total,
    velocity_reward,
)

TARGET = np.array([0.015, 0.0])


def _displacement_for_diff(diff):
    return TARGET * (1.0 + diff)


def test_velocity_reward_exact_tracking_is_one():
    assert velocity_reward(TARGET, TARGET) == pytest.approx(1.0)


def test_velocity_reward_under_speed_gaussian():
    assert velocity_reward(_displacement_for_diff(-0.25), TARGET) == pytest.approx(math.exp(-1.0))


def test_velocity_reward_over_speed_bump():
    expected = math.exp(1.0 - 1.0 / (1.0 - 0.25))
    assert velocity_reward(_displacement_for_diff(0.1), TARGET) == pytest.approx(expected)


@pytest.mark.parametrize("diff", [0.2, 0.25, 1.0])
def test_velocity_reward_beyond_band_is_zero(diff):
    assert velocity_reward(_displacement_for_diff(diff), TARGET) == 0.0


def test_velocity_reward_ignores_perpendicular_motion_and_rotates():
    sideways = np.array([0.015, 0.01])
    assert velocity_reward(sideways, TARGET) == pytest.approx(1.0)
    yaw = 0.7
    rot = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
    d = _displacement_for_diff(-0.25)
    assert velocity_reward(rot @ d, rot @ TARGET) == pytest.approx(math.exp(-1.0))


def test_velocity_reward_zero_target_is_zero_not_nan():
    assert velocity_reward([0.01, 0.0], [0.0, 0.0]) == 0.0
    batch = velocity_reward(np.ones((3, 2)), np.zeros((3, 2)))
    np.testing.assert_array_equal(batch, np.zeros(3))


def test_velocity_reward_batched():
    diffs = np.array([-0.25, 0.0, 0.1, 0.25])
    d = TARGET[None, :] * (1.0 + diffs[:, None])
    expected = [math.exp(-1.0), 1.0, math.exp(1.0 - 1.0 / 0.75), 0.0]
    np.testing.assert_allclose(velocity_reward(d, np.broadcast_to(TARGET, d.shape)), expected)


@given(
    st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
    st.lists(st.floats(-1e3, 1e3), min_size=2, max_size=2),
)
def test_velocity_reward_in_unit_interval(d, t):
    r = velocity_reward(d, t)
    assert 0.0 <= r <= 1.0


def test_overshoot_penalty_slopes_back_from_any_overshoot():
    penalised = RewardConfig(overshoot_penalty=0.5)
    assert velocity_reward(TARGET, TARGET, penalised) == pytest.approx(1.0)
    # At twice the target the paper's term is flat 0; the penalty is -k diff.
    assert velocity_reward(2 * TARGET, TARGET, penalised) == pytest.approx(-0.5)
    speeds = np.linspace(1.3, 3.0, 18)[:, None] * TARGET
    rewards = velocity_reward(speeds, np.tile(TARGET, (18, 1)), penalised)
    assert np.all(np.diff(rewards) < 0)
    # Under-speed (and standing) are the paper's: the start of training is unchanged.
    for scale in (0.0, 0.5, 0.9):
        assert velocity_reward(scale * TARGET, TARGET, penalised) == \
            pytest.approx(velocity_reward(scale * TARGET, TARGET))
    with pytest.raises(ValueError, match="overshoot_penalty"):
        RewardConfig(overshoot_penalty=-1.0)


def test_config_rejects_band_beyond_bump_zero():
    with pytest.raises(ValueError, match="overshoot_band"):
        RewardConfig(overshoot_band=0.3)
    with pytest.raises(ValueError, match="stability_mode"):
        RewardConfig(stability_mode="max")


def test_stability_modes():
    up = np.array([0.3, -0.4])
    assert stability_reward(up, "norm") == pytest.approx(-0.5)
    assert stability_reward(up, "signed_sum") == pytest.approx(-0.1)
    np.testing.assert_allclose(stability_reward(np.zeros((5, 2))), np.zeros(5))
    with pytest.raises(ValueError):
        stability_reward(up, "max")


def test_tilt_components_of_pitched_body():
    pitch = 0.3
    c, s = np.cos(pitch), np.sin(pitch)
    rot_y = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    np.testing.assert_allclose(tilt_components(rot_y), [-s, 0.0])
    assert stability_reward(tilt_components(rot_y)) == pytest.approx(-s)
    np.testing.assert_allclose(tilt_components(np.stack([np.eye(3), rot_y])), [[0, 0], [-s, 0]])


def test_contact_reward():
    g = np.array([1.0, 0.0, 0.5, 1.0])
    ref = np.array([1.0, -1.0, 1.0, -1.0])
    assert contact_reward(g, ref) == pytest.approx((1.0 + 0.0 + 0.5 - 1.0) / 4.0)
    assert contact_reward(np.ones(4), np.ones(4)) == pytest.approx(1.0)
    with pytest.raises(ValueError):
        contact_reward(np.ones(3), np.ones(3))


def test_energy_reward():
    tau = np.array([1.0, -2.0] + [0.0] * 10)
    qdot = np.array([3.0, 4.0] + [0.0] * 10)
    assert energy_reward(tau, qdot) == pytest.approx(-5.0)
    np.testing.assert_allclose(energy_reward(np.ones((2, 12)), -np.ones((2, 12))), [-12, -12])


def test_reward_terms_weighted_by_dt():
    cfg = RewardConfig()
    tau = np.array([1.0, -2.0] + [0.0] * 10)
    qdot = np.array([3.0, 4.0] + [0.0] * 10)
    terms = reward_terms(TARGET, TARGET, [0.3, -0.4], np.ones(4), np.ones(4), tau, qdot, config=cfg)
    dt = 0.025
    assert terms["velocity"] == pytest.approx(1.0 * 1.0 * dt)
    assert terms["stability"] == pytest.approx(1.5 * -0.5 * dt)
    assert terms["contact"] == pytest.approx(2.0 * 1.0 * dt)
    assert terms["energy"] == pytest.approx(1e-4 * -5.0 * dt)
    assert total(terms) == pytest.approx(dt * (1.0 - 0.75 + 2.0 - 5e-4))
    signed = reward_terms(
        TARGET,
        TARGET,
        [0.3, -0.4],
        np.ones(4),
        np.ones(4),
        tau,
        qdot,
        config=RewardConfig(stability_mode="signed_sum"),
    )
    assert signed["stability"] == pytest.approx(1.5 * -0.1 * dt)


def test_reward_terms_batched():
    n = 3
    terms = reward_terms(
        np.tile(TARGET, (n, 1)),
        np.tile(TARGET, (n, 1)),
        np.zeros((n, 2)),
        np.ones((n, 4)),
        np.ones((n, 4)),
        np.zeros((n, 12)),
        np.zeros((n, 12)),
    )
    np.testing.assert_allclose(total(terms), np.full(n, 0.025 * 3.0))


def test_heading_reward_is_minus_the_angle_to_the_target():
    target = [0.015, 0.0]
    for angle_deg in (0.0, 20.0, -35.0, 90.0, 180.0):
        a = math.radians(angle_deg)
        assert heading_reward([math.cos(a), math.sin(a)], target) == pytest.approx(-abs(a))
    steer = [0.015, 0.0075]  # the target turned back towards y = 0 by atan(0.5)
    assert heading_reward([1.0, 0.0], steer) == pytest.approx(-math.atan(0.5))
    assert heading_reward([1.0, 0.0], [0.0, 0.0]) == 0.0
    batch = heading_reward(np.array([[1.0, 0.0], [0.0, 1.0]]), np.array([[1.0, 0.0]] * 2))
    np.testing.assert_allclose(batch, [0.0, -math.pi / 2])


def test_heading_term_only_when_weighted():
    tau, qdot = np.zeros(12), np.zeros(12)
    args = (TARGET, TARGET, [0.0, 0.0], np.ones(4), np.ones(4), tau, qdot)
    assert "heading" not in reward_terms(*args)
    cfg = RewardConfig(w_heading=0.5)
    terms = reward_terms(*args, config=cfg, heading_xy=[0.0, 1.0])
    assert terms["heading"] == pytest.approx(-0.5 * math.pi / 2 * cfg.control_dt_s)
    with pytest.raises(ValueError, match="needs heading_xy"):
        reward_terms(*args, config=cfg)
    with pytest.raises(ValueError, match="w_heading must be finite and >= 0"):
        RewardConfig(w_heading=-1.0)


SWING_FR_STANCE_REST = np.array([-1.0, 1.0, 1.0, 1.0])


def test_clearance_points_run_ahead_along_the_heading():
    cfg = RewardConfig(clearance_lookahead_m=0.15, clearance_samples=3)
    feet = np.array([[0.2, -0.1], [0.2, 0.1], [0.0, -0.1], [0.0, 0.1]])
    points = clearance_points(feet, [0.0, 2.0], cfg)  # heading +y, not normalised
    assert points.shape == (4, 4, 2)
    np.testing.assert_allclose(points[1, :, 0], 0.2)
    np.testing.assert_allclose(points[1, :, 1], [0.1, 0.15, 0.2, 0.25])


def test_clearance_reward_before_a_9cm_hurdle():
    cfg = RewardConfig(clearance_rise_m=0.02, clearance_margin_m=0.03)
    hurdle = np.array([[0.0, 0.0, 0.09, 0.0]] + [[0.0] * 4] * 3)  # a bar 10 cm ahead of FR
    # FR in swing 1.5 cm above the bar's top: half the margin, so 0.5 / 4.
    assert clearance_reward([0.105, 0.0, 0.0, 0.0], hurdle, SWING_FR_STANCE_REST, cfg) == (
        pytest.approx(0.125))
    assert clearance_reward([0.20, 0.0, 0.0, 0.0], hurdle, SWING_FR_STANCE_REST, cfg) == 0.25
    assert clearance_reward([0.07, 0.0, 0.0, 0.0], hurdle, SWING_FR_STANCE_REST, cfg) == 0.0
    stance = np.ones(4)  # the same height in reference stance earns nothing
    assert clearance_reward([0.20, 0.0, 0.0, 0.0], hurdle, stance, cfg) == 0.0


def test_clearance_reward_is_zero_on_flat_ground_small_bumps_and_going_down():
    cfg = RewardConfig(clearance_rise_m=0.02)
    feet_z, swing = np.full(4, 0.10), -np.ones(4)
    assert clearance_reward(feet_z, np.zeros((4, 4)), swing, cfg) == 0.0
    bump = np.tile([0.0, 0.01, 0.015, 0.0], (4, 1))  # 1.5 cm: under the rise threshold
    assert clearance_reward(feet_z, bump, swing, cfg) == 0.0
    down = np.tile([0.09, 0.09, 0.0, 0.0], (4, 1))  # off the top of a step
    assert clearance_reward(feet_z, down, swing, cfg) == 0.0
    stair = np.tile([0.0, 0.0, 0.09, 0.09], (4, 1))  # every swing foot 1 cm over the next step
    assert clearance_reward(feet_z, stair, swing, cfg) == pytest.approx(1.0 / 3.0)


def test_clearance_reward_batched_and_checked():
    z = np.array([[0.2, 0.0, 0.0, 0.0], [0.0] * 4])
    terrain = np.zeros((2, 4, 4))
    terrain[:, 0, 3] = 0.05
    np.testing.assert_allclose(
        clearance_reward(z, terrain, np.tile(SWING_FR_STANCE_REST, (2, 1))), [0.25, 0.0])
    with pytest.raises(ValueError, match="need foot_z"):
        clearance_reward(np.zeros(3), np.zeros((4, 4)), SWING_FR_STANCE_REST)


def test_clearance_term_only_when_weighted():
    tau, qdot = np.zeros(12), np.zeros(12)
    args = (TARGET, TARGET, [0.0, 0.0], np.ones(4), SWING_FR_STANCE_REST, tau, qdot)
    assert "clearance" not in reward_terms(*args)
    cfg = RewardConfig(w_clearance=4.0)
    hurdle = np.zeros((4, 4))
    hurdle[0, 2] = 0.09
    terms = reward_terms(*args, config=cfg, clearance=([0.2, 0.0, 0.0, 0.0], hurdle))
    assert terms["clearance"] == pytest.approx(4.0 * 0.25 * cfg.control_dt_s)
    with pytest.raises(ValueError, match="needs clearance"):
        reward_terms(*args, config=cfg)
    for bad in ({"w_clearance": -1.0}, {"clearance_margin_m": 0.0},
                {"clearance_lookahead_m": float("nan")}, {"clearance_samples": 0}):
        with pytest.raises(ValueError, match="must be"):
            RewardConfig(**bad)
