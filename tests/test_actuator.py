"""The motor's torque-speed envelope (`LocomotionConfig.actuator`)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import loco_suite
from loco_suite.tasks.actuator import ActuatorModel, torque_limits


def test_available_torque_falls_with_speed_while_driving():
    model = ActuatorModel()
    low, high = torque_limits([0.0, 10.5, -10.5, 21.0, 30.0], model)
    np.testing.assert_allclose(high, [33.5, 16.75, 33.5, 0.0, 0.0])
    np.testing.assert_allclose(low, [-33.5, -33.5, -16.75, -33.5, -33.5])


@pytest.mark.parametrize("task_kwargs", [{}, {"actions": {"rate_limit_mode": "control_step"}}])
def test_a_fast_joint_gets_less_torque_from_its_motor(task_kwargs):
    """A calf turning at 15 rad/s has at most 33.5 (1 - 15/21) N m left to drive it further,
    whether Kd is in the actuator or is joint damping; without the model, the peak."""
    def driving_torque(**kwargs) -> float:
        env = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=0.0, **task_kwargs,
                              **kwargs)
        env.reset()
        model, data = env.physics.model.ptr, env.physics.data.ptr
        dof = env.task.walker.addresses(env.physics).dof[2]  # FR calf
        data.qvel[dof] = 15.0
        env.step(np.zeros(12))  # sets this step's ranges from the velocity at its start
        data.qvel[dof] = 15.0
        data.ctrl[2] = 4.0  # far beyond the joint: the PD asks for all it has, forward
        data.qpos[env.task.walker.addresses(env.physics).qpos[2]] = -2.0
        mujoco.mj_forward(model, data)
        return float(data.qfrc_actuator[dof])

    assert driving_torque(actuator={}) == pytest.approx(33.5 * (1.0 - 15.0 / 21.0))
    assert driving_torque() > 14.0  # Kp times the error bound, or the motor's 33.5


def test_friction_loss_and_bad_parameters():
    env = loco_suite.load("a1", "flat_trot", actuator={"friction_loss_nm": 0.3})
    env.reset()
    addr = env.task.walker.addresses(env.physics)
    np.testing.assert_allclose(env.physics.model.ptr.dof_frictionloss[addr.dof], 0.3)
    with pytest.raises(ValueError, match="no_load_speed_radps"):
        ActuatorModel(no_load_speed_radps=0.0)
