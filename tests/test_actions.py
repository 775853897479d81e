"""Tests of loco_suite.tasks.actions."""

import numpy as np
import pytest
import scipy.signal

from loco_suite.tasks.actions import (
    ActionConfig,
    ActionPipeline,
    butterworth_coefficients,
)

OFFSET = np.array([0.0, 0.67, -1.25] * 4)
NO_RATE_LIMIT = ActionConfig(enable_rate_limit=False)


def test_filter_coefficients_match_paper():
    b, a = butterworth_coefficients(ActionConfig())
    np.testing.assert_allclose(b, [0.2452, 0.2452], atol=1e-4)
    np.testing.assert_allclose(a, [1.0, -0.5095], atol=1e-4)


def test_reset_is_steady_state():
    pipe = ActionPipeline(NO_RATE_LIMIT)
    pipe.reset(OFFSET)
    for _ in range(5):
        np.testing.assert_allclose(pipe(np.zeros(12), OFFSET), OFFSET)


@pytest.mark.parametrize("order", [1, 2])
def test_filter_matches_scipy_lfilter(order):
    cfg = ActionConfig(filter_order=order, enable_rate_limit=False)
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.5, 0.5, size=(50, 12))  # inside the clip
    q0 = OFFSET + rng.normal(0.0, 0.1, size=12)
    pipe = ActionPipeline(cfg)
    pipe.reset(q0)
    ours = np.stack([pipe(a, q0) for a in actions])
    b, a = butterworth_coefficients(cfg)
    zi = scipy.signal.lfilter_zi(b, a)[:, None] * q0[None, :]
    ref, _ = scipy.signal.lfilter(b, a, actions + OFFSET, axis=0, zi=zi)
    np.testing.assert_allclose(ours, ref, atol=1e-12)


def test_first_step_hand_computed():
    pipe = ActionPipeline(NO_RATE_LIMIT)
    pipe.reset(OFFSET)
    action = np.full(12, 0.4)
    b0 = butterworth_coefficients(ActionConfig())[0][0]
    # From steady state at OFFSET, a step of 0.4 rad moves the output by b0 * 0.4.
    np.testing.assert_allclose(pipe(action, OFFSET), OFFSET + b0 * 0.4)


def test_clip_and_offset_without_filter():
    pipe = ActionPipeline(ActionConfig(enable_filter=False, enable_rate_limit=False))
    pipe.reset(OFFSET)
    action = np.array([2.0, -3.0, 0.1] * 4)
    np.testing.assert_allclose(pipe(action, OFFSET), OFFSET + np.array([0.5, -0.5, 0.1] * 4))


def test_rate_limit_clamps_large_request():
    pipe = ActionPipeline(ActionConfig(enable_filter=False, clip_rad=2.0))
    assert pipe.config.rate_limit_mode == "control_step"  # the default
    q = OFFSET.copy()
    pipe.reset(q)
    out = pipe(np.full(12, 1.0), q)
    np.testing.assert_allclose(out, q + 0.15)
    np.testing.assert_allclose(pipe(np.full(12, -1.0), q), q - 0.15)


def test_physics_step_mode_leaves_the_bound_to_the_actuators():
    pipe = ActionPipeline(ActionConfig(enable_filter=False, clip_rad=2.0,
                                       rate_limit_mode="physics_step"))
    pipe.reset(OFFSET)
    np.testing.assert_allclose(pipe(np.full(12, 1.0), OFFSET), OFFSET + 1.0)
    with pytest.raises(ValueError, match="physics_step"):
        ActionConfig(rate_limit_mode="substep")


def test_nan_holds_previous_target():
    pipe = ActionPipeline()
    pipe.reset(OFFSET)
    first = pipe(np.full(12, 0.3), OFFSET)
    action = np.full(12, 0.3)
    action[[2, 7]] = np.nan
    second = pipe(action, OFFSET)
    assert pipe.last_num_sanitised == 2
    np.testing.assert_allclose(second[[2, 7]], first[[2, 7]])
    assert np.all(np.isfinite(second))
    # Joints that were not NaN continued filtering towards the command.
    assert np.all(second[[0, 1]] > first[[0, 1]])
    # The skipped joint resumes as if the NaN step had not happened.
    third = pipe(np.full(12, 0.3), OFFSET)
    np.testing.assert_allclose(third[2], second[5], atol=1e-12)  # same offset, no NaN
    assert pipe.last_num_sanitised == 0


def test_nan_right_after_reset_holds_current_angle():
    pipe = ActionPipeline()
    q = OFFSET + 0.05
    pipe.reset(q)
    np.testing.assert_allclose(pipe(np.full(12, np.nan), q), q)
    assert pipe.last_num_sanitised == 12


def test_inf_and_huge_are_clipped():
    pipe = ActionPipeline(ActionConfig(enable_filter=False, enable_rate_limit=False))
    pipe.reset(OFFSET)
    action = np.zeros(12)
    action[0], action[1], action[2] = np.inf, -np.inf, 1e300
    out = pipe(action, OFFSET)
    np.testing.assert_allclose(out[:3], OFFSET[:3] + np.array([0.5, -0.5, 0.5]))
    assert pipe.last_num_sanitised == 2


def test_batch_matches_single():
    rng = np.random.default_rng(1)
    n = 4
    q0 = OFFSET + rng.normal(0.0, 0.05, size=(n, 12))
    actions = rng.uniform(-1.0, 1.0, size=(10, n, 12))
    batch = ActionPipeline()
    batch.reset(q0)
    batch_out = np.stack([batch(a, q0) for a in actions])
    for i in range(n):
        single = ActionPipeline()
        single.reset(q0[i])
        single_out = np.stack([single(a[i], q0[i]) for a in actions])
        np.testing.assert_allclose(batch_out[:, i], single_out, atol=1e-12)


def test_errors():
    pipe = ActionPipeline()
    with pytest.raises(RuntimeError):
        pipe(np.zeros(12), OFFSET)
    pipe.reset(OFFSET)
    with pytest.raises(ValueError):
        pipe(np.zeros(11), OFFSET)
    with pytest.raises(ValueError):
        ActionPipeline(num_joints=8)
    with pytest.raises(ValueError):
        ActionConfig(filter_cutoff_hz=25.0)


def test_limit_aware_bound_keeps_targets_inside_the_joint_ranges():
    import loco_suite

    low, high = np.full(12, -0.4), np.full(12, 0.4)
    config = ActionConfig(joint_limit_margin_rad=0.05, enable_filter=False,
                          enable_rate_limit=False, offset_pose_rad=(0.0,) * 12)
    pipeline = ActionPipeline(config, joint_range_rad=(low, high))
    pipeline.reset(np.zeros(12))
    target = pipeline(np.array([0.5, -0.5, 0.2] * 4), np.zeros(12))
    np.testing.assert_allclose(target, [0.35, -0.35, 0.2] * 4)
    with pytest.raises(ValueError, match="joint_range_rad"):
        ActionPipeline(config)
    with pytest.raises(ValueError, match="joint_limit_margin_rad"):
        ActionConfig(joint_limit_margin_rad=-0.1)
    env = loco_suite.load("a1", "flat_trot", seed=0, actions={"joint_limit_margin_rad": 0.05})
    env.reset()
    joints = env.physics.bind(env.task.walker.joints)
    calf_max = joints.range[2, 1]
    for _ in range(30):  # the calf asked to fold past its stop
        env.step(np.array([0.0, 0.0, 0.5] * 4))
    assert env.physics.data.ctrl[2] == pytest.approx(calf_max - 0.05)


def test_joint_limit_margin_refuses_bad_values_and_ranges_it_would_close():
    low, high = np.full(12, -0.4), np.full(12, 0.4)
    with pytest.raises(ValueError, match="joint_limit_margin_rad"):
        ActionConfig(joint_limit_margin_rad=float("nan"))
    with pytest.raises(ValueError, match="no room"):
        ActionPipeline(ActionConfig(joint_limit_margin_rad=0.4), joint_range_rad=(low, high))
