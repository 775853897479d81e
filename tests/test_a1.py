"""The A1 model: mass, joints, PD control, standing."""

import mujoco
import numpy as np
import pytest
from dm_control import mjcf

from loco_suite.arenas import Flat
from loco_suite.walkers.a1 import A1, LEG_NAMES, STAND_POSE_RAD, TORQUE_LIMIT_NM

JOINT_TABLE = {
    "hip": ((1, 0, 0), (-0.80285, 0.80285)),
    "thigh": ((0, 1, 0), (-1.0472, 4.18879)),
    "calf": ((0, 1, 0), (-2.69653, -0.9163)),
}


def make_physics(fixed_base: bool = False, base_height_m: float = 0.32,
                 position_error_limit_rad: float | None = None):
    arena, walker = Flat(), A1()
    if position_error_limit_rad is not None:
        walker.limit_position_error(position_error_limit_rad)
    if fixed_base:
        arena.attach(walker).pos = (0, 0, 1.0)
    else:
        arena.add_free_entity(walker)
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    if not fixed_base:
        walker.set_pose(physics, position=(0, 0, base_height_m), quaternion=(1, 0, 0, 0))
    physics.bind(walker.joints).qpos = STAND_POSE_RAD
    physics.bind(walker.actuators).ctrl = STAND_POSE_RAD
    return physics, walker


def test_total_mass():
    physics, _ = make_physics()
    assert physics.model.body_mass.sum() == pytest.approx(12.45, abs=0.05)


def test_joint_axes_and_ranges():
    physics, walker = make_physics()
    assert len(walker.joints) == 12
    for joint in walker.joints:
        kind = joint.name.split("_")[1]
        axis, limits = JOINT_TABLE[kind]
        bound = physics.bind(joint)
        np.testing.assert_allclose(bound.axis, axis)
        np.testing.assert_allclose(bound.range, limits)
    names = [j.name for j in walker.joints]
    assert names[::3] == [f"{leg}_hip_joint" for leg in LEG_NAMES]


def test_feet_and_trunk_names():
    physics, walker = make_physics()
    assert [g.name for g in walker.foot_geoms] == [f"{leg}_foot" for leg in LEG_NAMES]
    assert walker.root_body.name == "trunk"
    np.testing.assert_allclose(physics.bind(walker.foot_geoms).size[:, 0], 0.02)


def test_torque_never_exceeds_limit():
    physics, walker = make_physics()
    rng = np.random.default_rng(0)
    model, data = physics.model.ptr, physics.data.ptr
    peak = 0.0
    for _ in range(100):
        physics.bind(walker.actuators).ctrl = rng.uniform(-3, 3, 12)
        for _ in range(10):
            mujoco.mj_step(model, data)
            peak = max(peak, np.abs(data.actuator_force).max())
    assert peak <= TORQUE_LIMIT_NM + 1e-9
    assert peak == pytest.approx(TORQUE_LIMIT_NM)  # the limit is actually reached


def test_pd_gains_are_the_papers():
    physics, walker = make_physics()
    gains = physics.bind(walker.actuators)
    np.testing.assert_allclose(gains.gainprm[:, 0], 100.0)
    np.testing.assert_allclose(gains.biasprm[:, 1], -100.0)
    np.testing.assert_allclose(-gains.biasprm[:, 2], np.tile([1.0, 2.0, 2.0], 4))


def test_standing_from_drop():
    physics, walker = make_physics(base_height_m=0.32)
    mujoco.mj_step(physics.model.ptr, physics.data.ptr, 2000)
    trunk = physics.bind(walker.root_body)
    assert trunk.xpos[2] == pytest.approx(0.27, abs=0.02)
    tilt_deg = np.degrees(np.arccos(trunk.xmat[8]))
    assert tilt_deg < 2.0
    assert np.abs(physics.bind(walker.joints).qvel).max() < 0.01


def test_joint_step_reaches_90_percent_within_100ms():
    physics, walker = make_physics(fixed_base=True)
    model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_step(model, data, 500)  # settle
    thigh = walker.joints[1]
    start = float(physics.bind(thigh).qpos[0])
    ctrl = STAND_POSE_RAD.copy()
    ctrl[1] = start + 0.3
    physics.bind(walker.actuators).ctrl = ctrl
    mujoco.mj_step(model, data, 100)
    assert physics.bind(thigh).qpos[0] - start >= 0.9 * 0.3


def test_position_error_limit_bounds_the_p_term_in_every_substep():
    """tau = Kp clip(q* - q, +-0.15) - Kd qdot, re-clipped at every 1 ms step (paper code)."""
    physics, walker = make_physics(fixed_base=True, position_error_limit_rad=0.15)
    model, data = physics.model.ptr, physics.data.ptr
    mujoco.mj_step(model, data, 500)  # settle
    thigh = walker.joints[1]
    dof = int(physics.bind(thigh).dofadr)
    start = float(physics.bind(thigh).qpos[0])
    ctrl = STAND_POSE_RAD.copy()
    ctrl[1] = start + 1.0
    physics.bind(walker.actuators).ctrl = ctrl
    mujoco.mj_step(model, data, 1)
    assert data.actuator_force[1] == pytest.approx(100.0 * 0.15)  # 15 N m, not 100
    mujoco.mj_step(model, data, 23)
    qvel = float(data.qvel[dof])  # the damping torque of a step uses the velocity at its start
    mujoco.mj_step(model, data, 1)  # the 25th: the end of one 25 ms control step
    torques = walker.joint_torques(physics)
    assert torques[1] == pytest.approx(15.0 - 2.0 * qvel, rel=1e-6)  # P bound minus Kd qdot
    mujoco.mj_step(model, data, 3 * 25)  # three more control steps
    travel = physics.bind(thigh).qpos[0] - start
    # The bound follows the joint, so it keeps pulling with 15 N m through every control step;
    # a target bounded once per control step (q + 0.15 at its start) pulls less and less as the
    # joint closes in, so over 100 ms the joint covers clearly less ground.
    once, once_walker = make_physics(fixed_base=True)
    mujoco.mj_step(once.model.ptr, once.data.ptr, 500)
    once_thigh = once.bind(once_walker.joints[1])
    once_start = float(once_thigh.qpos[0])
    for _ in range(4):
        ctrl[1] = float(once_thigh.qpos[0]) + 0.15
        once.bind(once_walker.actuators).ctrl = ctrl
        mujoco.mj_step(once.model.ptr, once.data.ptr, 25)
    assert travel > 1.3 * (once_thigh.qpos[0] - once_start)


def test_position_error_limit_rejects_bad_limits():
    with pytest.raises(ValueError, match="limit_rad"):
        A1().limit_position_error(0.0)


def test_knee_stiffness_is_a_task_setting_that_halves_a_standing_knees_sag():
    """`kp_nm_per_rad` sets each joint kind's Kp: at 200 N m/rad a standing robot's knees sag
    about half as far below their targets as at the paper's 100 (the same load torque)."""
    import loco_suite

    sag = {}
    for knee_kp in (100.0, 200.0):
        env = loco_suite.load("a1", "flat_trot", seed=0, kp_nm_per_rad=(100.0, 100.0, knee_kp))
        env.reset()
        actuators = env.physics.bind(env.task.walker.actuators)
        np.testing.assert_array_equal(actuators.gainprm[:, 0], [100.0, 100.0, knee_kp] * 4)
        np.testing.assert_array_equal(actuators.biasprm[:, 1], [-100.0, -100.0, -knee_kp] * 4)
        for _ in range(40):  # 1 s at the offset pose
            env.step(np.zeros(12))
        joints = env.physics.bind(env.task.walker.joints)
        sag[knee_kp] = np.abs(joints.qpos - env.physics.data.ctrl)[2::3]
    np.testing.assert_allclose(sag[200.0] / sag[100.0], 0.5, atol=0.05)
    bounded = loco_suite.load("a1", "flat_trot", kp_nm_per_rad=(100.0, 100.0, 200.0),
                              actions={"rate_limit_mode": "physics_step"})
    force = bounded.physics.bind(bounded.task.walker.actuators).forcerange[:3, 1]
    np.testing.assert_allclose(force, [15.0, 15.0, 30.0])  # Kp times the 0.15 rad bound
    with pytest.raises(ValueError, match="kp_nm_per_rad.*hip.*thigh.*calf"):
        loco_suite.load("a1", "flat_trot", kp_nm_per_rad=(100.0, 100.0))
