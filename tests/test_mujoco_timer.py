"""`disable_mujoco_timer`: MuJoCo's per-stage clock off, the physics unchanged."""

import mujoco
import numpy as np

import loco_suite
from loco_suite.simulation.physics_stepping import disable_mujoco_timer


def test_disabled_timer_leaves_the_physics_unchanged():
    """Two copies of a trotting task's model stepped 50 control steps with the bindings'
    clock and without it: the same state bit for bit, and no time recorded without it."""
    env = loco_suite.load("a1", "flat_trot", seed=0)
    model = env.physics.model.ptr
    timed, untimed = mujoco.MjData(model), mujoco.MjData(model)
    ctrl = np.random.default_rng(0).uniform(-0.3, 0.3, (50, model.nu))
    try:
        for data, off in ((timed, False), (untimed, True)):
            if off:
                assert disable_mujoco_timer()
            for step_ctrl in ctrl:
                data.ctrl[:] = step_ctrl
                mujoco.mj_step(model, data, 25)
    finally:
        mujoco.set_mjcb_time(None)  # the bindings' clock again, for the other tests
    step = mujoco.mjtTimer.mjTIMER_STEP
    assert timed.timer[step].duration > 0.0
    assert untimed.timer[step].duration == 0.0
    assert untimed.timer[step].number == timed.timer[step].number == 50 * 25
    np.testing.assert_array_equal(untimed.qpos, timed.qpos)
    np.testing.assert_array_equal(untimed.qvel, timed.qvel)
