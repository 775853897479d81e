"""Tests of loco_suite.tasks.rewards against hand-computed values."""

import dataclasses
import importlib
import math
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import loco_suite
from loco_suite.tasks.orientation import heading_components, tilt_components, upright_z
from loco_suite.tasks.reward_terms import REWARD_TERMS, RewardInputs, reward_terms, total
from loco_suite.tasks.rewards import (
    RewardConfig,
    builtin_weights,
    clearance_points,
    clearance_reward,
    contact_reward,
    energy_reward,
    heading_reward,
    joint_limit_reward,
    stability_reward,
    velocity_reward,
)
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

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
    s = np.sin(pitch)
    pitched = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])  # about body y
    np.testing.assert_allclose(tilt_components(pitched), [-s, 0.0])
    assert stability_reward(tilt_components(pitched)) == pytest.approx(-s)
    level = np.array([1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(tilt_components(np.stack([level, pitched])), [[0, 0], [-s, 0]])


def test_orientation_components_are_mujocos_rotation_matrix():
    """Tilt (R20, R21), heading (R00, R10) and upright R22 of random unit quaternions."""
    quats = np.random.default_rng(0).normal(size=(50, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    matrices = np.empty((50, 9))
    for quat, matrix in zip(quats, matrices, strict=True):
        mujoco.mju_quat2Mat(matrix, quat)
    matrices = matrices.reshape(50, 3, 3)
    np.testing.assert_allclose(tilt_components(quats), matrices[:, 2, :2], atol=1e-14)
    np.testing.assert_allclose(heading_components(quats), matrices[:, :2, 0], atol=1e-14)
    np.testing.assert_allclose(upright_z(quats), matrices[:, 2, 2], atol=1e-14)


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
    terms = reward_terms(
        RewardInputs(TARGET, TARGET, [0.3, -0.4], np.ones(4), np.ones(4), tau, qdot), cfg)
    dt = 0.025
    assert terms["velocity"] == pytest.approx(1.0 * 1.0 * dt)
    assert terms["stability"] == pytest.approx(1.5 * -0.5 * dt)
    assert terms["contact"] == pytest.approx(2.0 * 1.0 * dt)
    assert terms["energy"] == pytest.approx(1e-4 * -5.0 * dt)
    assert total(terms) == pytest.approx(dt * (1.0 - 0.75 + 2.0 - 5e-4))
    signed = reward_terms(
        RewardInputs(TARGET, TARGET, [0.3, -0.4], np.ones(4), np.ones(4), tau, qdot),
        RewardConfig(stability_mode="signed_sum"),
    )
    assert signed["stability"] == pytest.approx(1.5 * -0.1 * dt)


def test_reward_terms_batched():
    n = 3
    terms = reward_terms(RewardInputs(
        np.tile(TARGET, (n, 1)),
        np.tile(TARGET, (n, 1)),
        np.zeros((n, 2)),
        np.ones((n, 4)),
        np.ones((n, 4)),
        np.zeros((n, 12)),
        np.zeros((n, 12)),
    ))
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
    assert "heading" not in reward_terms(RewardInputs(*args))
    cfg = RewardConfig(w_heading=0.5)
    terms = reward_terms(RewardInputs(*args, heading_xy=[0.0, 1.0]), cfg)
    assert terms["heading"] == pytest.approx(-0.5 * math.pi / 2 * cfg.control_dt_s)
    with pytest.raises(ValueError, match="needs heading_xy"):
        reward_terms(RewardInputs(*args), cfg)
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
    assert "clearance" not in reward_terms(RewardInputs(*args))
    cfg = RewardConfig(w_clearance=4.0)
    hurdle = np.zeros((4, 4))
    hurdle[0, 2] = 0.09
    terms = reward_terms(
        RewardInputs(*args, foot_z=[0.2, 0.0, 0.0, 0.0], terrain_z=hurdle), cfg)
    assert terms["clearance"] == pytest.approx(4.0 * 0.25 * cfg.control_dt_s)
    with pytest.raises(ValueError, match="needs clearance"):
        reward_terms(RewardInputs(*args), cfg)
    for bad in ({"w_clearance": -1.0}, {"clearance_margin_m": 0.0},
                {"clearance_lookahead_m": float("nan")}, {"clearance_samples": 0}):
        with pytest.raises(ValueError, match="must be"):
            RewardConfig(**bad)


CALF_RANGE_RAD = (-2.69653, -0.9163)  # the A1's knee (loco_suite/assets/a1.xml)


def test_joint_limit_reward_counts_the_last_margin_of_each_range():
    low, high = np.full(12, CALF_RANGE_RAD[0]), np.full(12, CALF_RANGE_RAD[1])
    q = np.full(12, -1.8)  # mid-range: nothing
    assert joint_limit_reward(q, (low, high), 0.03) == 0.0
    q[0] = high[0] - 0.01  # 2 cm rad into the 3 cm margin
    q[1] = high[1] + 0.02  # 2 cm rad past the stop: 5 cm rad
    q[2] = low[2] - 0.01  # past the other stop: 4 cm rad
    assert joint_limit_reward(q, (low, high), 0.03) == pytest.approx(-(0.02 + 0.05 + 0.04))
    assert joint_limit_reward(q, (low, high), 0.0) == pytest.approx(-(0.02 + 0.01))
    batch = joint_limit_reward(np.stack([q, np.full(12, -1.8)]), (low, high), 0.03)
    np.testing.assert_allclose(batch, [-0.11, 0.0])


def test_joint_limit_term_only_when_weighted_and_in_the_env():
    tau, qdot = np.zeros(12), np.zeros(12)
    args = (TARGET, TARGET, [0.0, 0.0], np.ones(4), np.ones(4), tau, qdot)
    assert "joint_limit" not in reward_terms(RewardInputs(*args))
    cfg = RewardConfig(w_joint_limit=30.0, joint_limit_soft_margin_rad=0.03)
    ranges = (np.full(12, CALF_RANGE_RAD[0]), np.full(12, CALF_RANGE_RAD[1]))
    q = np.full(12, -1.8)
    q[5] = CALF_RANGE_RAD[1]  # at the stop: the whole 3 cm rad margin
    terms = reward_terms(RewardInputs(*args, joint_pos=q, joint_range_rad=ranges), cfg)
    assert terms["joint_limit"] == pytest.approx(-30.0 * 0.03 * cfg.control_dt_s)
    with pytest.raises(ValueError, match="needs joint_pos"):
        reward_terms(RewardInputs(*args), cfg)
    for bad in ({"w_joint_limit": -1.0}, {"joint_limit_soft_margin_rad": float("nan")}):
        with pytest.raises(ValueError, match="must be"):
            RewardConfig(**bad)
    env = loco_suite.load("a1", "flat_trot", seed=0, reward={"w_joint_limit": 30.0,
                                                              "joint_limit_soft_margin_rad": 0.85})
    env.reset()
    env.step(np.zeros(12))
    joints = env.physics.bind(env.task.walker.joints)
    expected = joint_limit_reward(joints.qpos, (joints.range[:, 0], joints.range[:, 1]), 0.85)
    assert expected < 0.0  # 0.85 rad of margin reaches the standing hips (0.80 rad in)
    assert env.task.reward_terms["joint_limit"] == pytest.approx(30.0 * expected * 0.025)

# --- user-defined terms: one function and one RewardConfig.extra_terms entry -----------------

TERM_MODULE = '''
import numpy as np

seen = []  # the values returned (the batch reuses its input buffers)


def lateral_drift(inputs, config):
    """Minus the step across the target direction (m), as in the rewards module's docstring."""
    d, t = np.asarray(inputs.displacement_xy), np.asarray(inputs.target_xy)
    cross = d[..., 1] * t[..., 0] - d[..., 0] * t[..., 1]
    seen.append(-np.abs(cross) / np.linalg.norm(t, axis=-1))
    return seen[-1]
'''


@pytest.fixture
def term_module(tmp_path, monkeypatch):
    """A user's module `my_reward_terms` on sys.path, for the "module:function" form."""
    (tmp_path / "my_reward_terms.py").write_text(TERM_MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "my_reward_terms", raising=False)
    yield importlib.import_module("my_reward_terms")
    sys.modules.pop("my_reward_terms", None)


def _recording_term(seen):
    """The callable form: minus the trunk's tilt, squared (records the values returned)."""
    def tilt_squared(inputs, config):
        seen.append(-np.sum(np.square(inputs.up_xy), axis=-1))
        return seen[-1]
    return tilt_squared


def _extra_forms(term_module):
    """(function as configured, the values it returned) of both forms."""
    seen = []
    return [("my_reward_terms:lateral_drift", term_module.seen), (_recording_term(seen), seen)]


def test_extra_term_follows_the_built_in_ones():
    seen = []
    cfg = RewardConfig(w_heading=0.5, extra_terms={"tilt2": (_recording_term(seen), 3.0)})
    inputs = RewardInputs(TARGET, TARGET, [0.3, -0.4], np.ones(4), np.ones(4), np.zeros(12),
                          np.zeros(12), heading_xy=[1.0, 0.0])
    terms = reward_terms(inputs, cfg)
    assert list(terms) == [*list(REWARD_TERMS)[:5], "tilt2"]
    assert seen == [-0.25]
    assert terms["tilt2"] == 3.0 * -0.25 * cfg.control_dt_s
    base = reward_terms(inputs, RewardConfig(w_heading=0.5))
    assert {k: v for k, v in terms.items() if k != "tilt2"} == base
    assert "tilt2" not in reward_terms(inputs, RewardConfig(
        extra_terms={"tilt2": (_recording_term([]), 0.0)}))  # weight 0: skipped
    batched = reward_terms(RewardInputs(*(np.stack([np.asarray(a, float)] * 3) for a in (
        TARGET, TARGET, [0.3, -0.4], np.ones(4), np.ones(4), np.zeros(12), np.zeros(12)))),
        RewardConfig(extra_terms={"const": (lambda inputs, config: 2.0, 1.0)}))
    np.testing.assert_array_equal(batched["const"], np.full(3, 2.0 * 0.025))  # a float: (n,)


def test_extra_term_changes_the_env_reward_by_weight_value_dt(term_module):
    weight = 0.5
    for function, seen in _extra_forms(term_module):
        base = loco_suite.load("a1", "flat_trot", seed=3)
        extra = loco_suite.load("a1", "flat_trot", seed=3,
                                reward={"extra_terms": {"user": (function, weight)}})
        base.reset()
        extra.reset()
        rng = np.random.default_rng(0)
        for step in range(5):
            action = rng.uniform(-0.3, 0.3, 12)
            a, b = base.step(action), extra.step(action)
            config = extra.task.config.reward
            term = extra.task.reward_terms["user"]
            assert len(seen) == step + 1
            assert term == weight * seen[-1] * config.control_dt_s
            assert term != 0.0
            assert b.reward == a.reward + term
            assert list(extra.task.reward_terms)[:-1] == list(base.task.reward_terms)


def test_extra_term_changes_the_batch_reward_by_weight_value_dt(term_module):
    weight = -2.0
    for function, seen in _extra_forms(term_module):
        def batch(**kwargs):
            return LocomotionBatch(
                [loco_suite.load("a1", "flat_trot", seed=10 + i, **kwargs) for i in range(2)])
        base = batch()
        extra = batch(reward={"extra_terms": [["user", [function, weight]]]})  # JSON-like
        rng = np.random.default_rng(0)
        for step in range(5):
            actions = rng.uniform(-0.3, 0.3, (2, 12))
            a, b = base.step(actions), extra.step(actions)
            term = b.reward_terms["user"]
            assert term.shape == (2,) and np.all(term != 0.0)
            assert len(seen) == step + 1 and seen[-1].shape == (2,)
            np.testing.assert_array_equal(term, weight * seen[-1] * 0.025)
            np.testing.assert_array_equal(b.reward, a.reward + term)
            assert list(b.reward_terms)[:-1] == list(a.reward_terms)


def _valid(inputs, config):
    return 0.0


@pytest.mark.parametrize(("extra", "problem"), [
    ({"drift": ("no_such_module_xyz:f", 1.0)}, "cannot import 'no_such_module_xyz:f'"),
    ({"drift": ("loco_suite.tasks.rewards:no_such_term", 1.0)}, "cannot import"),
    ({"drift": ("loco_suite.tasks.rewards", 1.0)}, "not of the form 'module:function'"),
    ({"drift": ("loco_suite.tasks.rewards:MIN_TARGET_NORM", 1.0)}, "is not callable"),
    ({"drift": (42, 1.0)}, "neither callable nor 'module:function'"),
    ({"velocity": (_valid, 1.0)}, "clashes with a built-in term"),
    ({"": (_valid, 1.0)}, "non-empty string"),
    ({"drift": (_valid, float("nan"))}, "weight must be finite"),
    ({"drift": (_valid, math.inf)}, "weight must be finite"),
    ({"drift": (_valid, "heavy")}, r"expected \(function, weight\)"),
    ({"drift": _valid}, r"expected \(function, weight\)"),
    ("drift", "expected a mapping"),
])
def test_bad_extra_terms_name_the_problem_and_the_built_in_terms(extra, problem):
    with pytest.raises(ValueError, match=problem) as error:
        RewardConfig(extra_terms=extra)
    assert list(builtin_weights()) == list(REWARD_TERMS)  # one weight field per built-in term
    for name, field in builtin_weights().items():
        assert f"{name} ({field})" in str(error.value)
    with pytest.raises(ValueError, match=problem):
        loco_suite.load("a1", "flat_trot", reward={"extra_terms": extra})


def test_extra_terms_round_trip_and_compare_equal(term_module):
    spec = {"user": ("my_reward_terms:lateral_drift", 0.5)}
    cfg = RewardConfig(extra_terms=spec)
    assert cfg.extra_terms == (("user", ("my_reward_terms:lateral_drift", 0.5)),)
    assert dataclasses.replace(cfg, w_heading=0.5).extra_terms == cfg.extra_terms
    assert RewardConfig(extra_terms=spec) == cfg
    assert hash(RewardConfig(extra_terms=spec)) == hash(cfg)
