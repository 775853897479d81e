"""Domain randomisation (`LocomotionConfig.randomization`): off by default, the physics and
sensors really change, the same for the same seed, and the batch randomises as one env does."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import loco_suite
from loco_suite.tasks import observations as keys
from loco_suite.tasks.randomization import Randomization, draw_dynamics
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

# Each dynamics option, a range far from nominal, and the model field it must change.
DYNAMICS = {
    "friction_scale": ((0.3, 0.4), "geom_friction"),
    "trunk_added_mass_kg": ((2.0, 3.0), "body_mass"),
    "trunk_com_offset_m": (0.03, "body_ipos"),
    "link_mass_scale": ((1.3, 1.5), "body_mass"),
    "motor_strength_scale": ((0.6, 0.7), "actuator_gainprm"),
    "kp_scale": ((1.3, 1.5), "actuator_gainprm"),
    "kd_scale": ((1.3, 1.5), "actuator_biasprm"),
    "joint_friction_loss_nm": ((0.2, 0.4), "dof_frictionloss"),
    "armature_scale": ((2.0, 3.0), "dof_armature"),
}


def _rollout(env, steps: int = 30) -> np.ndarray:
    env.reset()
    for _ in range(steps):
        env.step(np.zeros(12))
    return env.physics.data.qpos.copy()


def test_off_by_default_and_nothing_drawn():
    env = loco_suite.load("a1", "flat_trot", seed=0)
    env.reset()
    assert env.task.config.randomization is None and env.task.episode_randomization == {}
    assert draw_dynamics(Randomization(), np.random.default_rng(0), 12) == {}


def test_a_nominal_fraction_of_the_episodes_draw_nothing():
    config = Randomization(friction_scale=(0.5, 1.5), observation_latency_steps=(0, 20),
                           nominal_fraction=0.25)
    rng = np.random.default_rng(3)
    draws = [draw_dynamics(config, rng, 12) for _ in range(400)]
    nominal = sum(d == {} for d in draws)
    assert 70 <= nominal <= 130  # 100 expected; binomial sd 8.7
    assert all(set(d) == {"friction_scale", "observation_latency_steps"} for d in draws if d)
    again = np.random.default_rng(3)
    assert [draw_dynamics(config, again, 12) for _ in range(400)] == draws
    always = Randomization(friction_scale=(0.5, 1.5), nominal_fraction=1.0)
    assert draw_dynamics(always, rng, 12) == {}
    env = loco_suite.load("a1", "flat_trot", seed=0, randomization=always)
    env.reset()
    plain = loco_suite.load("a1", "flat_trot", seed=0)
    np.testing.assert_array_equal(_rollout(env), _rollout(plain))  # the nominal robot


@pytest.mark.parametrize("name", sorted(DYNAMICS))
def test_each_dynamics_option_changes_the_model_and_the_motion(name):
    value, field = DYNAMICS[name]
    nominal = loco_suite.load("a1", "flat_trot", seed=4)
    env = loco_suite.load("a1", "flat_trot", seed=4, randomization={name: value})
    nominal_qpos, qpos = _rollout(nominal), _rollout(env)
    drawn = env.task.episode_randomization[name]
    if isinstance(value, tuple):
        assert np.all((value[0] <= np.asarray(drawn)) & (np.asarray(drawn) <= value[1]))
    else:
        assert np.all(np.abs(drawn) <= value)
    before = getattr(nominal.physics.model.ptr, field)
    after = getattr(env.physics.model.ptr, field)
    assert not np.array_equal(before, after), field
    assert not np.allclose(nominal_qpos, qpos, atol=1e-6)  # the robot moves otherwise
    again = loco_suite.load("a1", "flat_trot", seed=4, randomization={name: value})
    np.testing.assert_array_equal(_rollout(again), qpos)  # the same for the same seed
    assert again.task.episode_randomization == env.task.episode_randomization
    other = loco_suite.load("a1", "flat_trot", seed=5, randomization={name: value})
    other.reset()
    assert other.task.episode_randomization != env.task.episode_randomization


def test_each_reset_starts_from_the_nominal_model():
    env = loco_suite.load("a1", "flat_trot", seed=1,
                          randomization={"trunk_added_mass_kg": (1.0, 3.0)})
    plain = loco_suite.load("a1", "flat_trot", seed=1)
    nominal = plain.physics.model.ptr.body_mass.copy()
    for _ in range(3):
        env.reset()
        trunk = int(env.physics.bind(env.task.walker.root_body).element_id)
        added = env.physics.model.ptr.body_mass - nominal
        assert added[trunk] == pytest.approx(env.task.episode_randomization[
            "trunk_added_mass_kg"])
        assert np.count_nonzero(added) == 1


def test_a_heavier_trunk_weighs_more_on_the_feet():
    def standing_load(**kwargs) -> float:
        env = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=0.0, **kwargs)
        _rollout(env, 40)
        return float(env.physics.data.ptr.sensordata[
            env.task.walker.addresses(env.physics).touch].sum())

    heavier = standing_load(randomization={"trunk_added_mass_kg": (3.0, 3.0)})
    assert heavier - standing_load() == pytest.approx(3.0 * 9.81, rel=0.15)


def test_imu_bias_and_map_offset_shift_the_first_observation_exactly():
    bias = {"imu_bias_rad": 0.05, "gyro_bias_radps": 0.2, "heightmap_offset_m": 0.03}
    nominal = loco_suite.load("a1", "flat_trot", seed=2, noise_scale=0.0).reset().observation
    env = loco_suite.load("a1", "flat_trot", seed=2, noise_scale=0.0, randomization=bias)
    first = env.reset().observation
    drawn = env.task.episode_randomization
    np.testing.assert_allclose(first[keys.IMU][-1] - nominal[keys.IMU][-1],
                               drawn["imu_bias_rad"] + drawn["gyro_bias_radps"], atol=1e-12)
    np.testing.assert_allclose(first[keys.HEIGHTMAP] - nominal[keys.HEIGHTMAP],
                               drawn["heightmap_offset_m"], atol=1e-12)


def test_map_drift_holes_and_outliers():
    """On flat ground every ray reads the same: past the drift, a reading is off by an
    outlier's +-0.2 m or not at all, and holes arrive in-painted (none reads max range)."""
    nominal = loco_suite.load("a1", "flat_trot", seed=2, noise_scale=0.0)
    env = loco_suite.load("a1", "flat_trot", seed=2, noise_scale=0.0, randomization={
        "heightmap_drift_mps": 0.1, "heightmap_hole_fraction": 0.3,
        "heightmap_outlier_fraction": 0.1, "heightmap_outlier_m": 0.2})
    nominal.reset(), env.reset()
    for _ in range(40):
        a, b = nominal.step(np.zeros(12)), env.step(np.zeros(12))
    drift = env.task.episode_randomization["heightmap_drift_mps"] * env.physics.data.time
    diff = b.observation[keys.HEIGHTMAP] - a.observation[keys.HEIGHTMAP] - drift
    outliers = np.isclose(np.abs(diff), 0.2)
    assert np.all(b.observation[keys.HEIGHTMAP] < 1.0)
    assert 5 <= outliers.sum() <= 60
    np.testing.assert_allclose(diff[~outliers], 0.0, atol=1e-6)  # only the drift


def test_the_batch_randomises_each_sub_env_as_it_would_alone():
    kwargs = {"randomization": {"friction_scale": (0.5, 1.5), "kp_scale": (0.8, 1.2),
                                "imu_bias_rad": 0.02, "heightmap_offset_m": 0.01,
                                "action_latency_steps": (0, 20),
                                "observation_latency_steps": (0, 20)}}
    alone = [loco_suite.load("a1", "flat_trot", seed=s, **kwargs) for s in range(3)]
    batch = LocomotionBatch([loco_suite.load("a1", "flat_trot", seed=s, **kwargs)
                             for s in range(3)])
    first = [env.reset().observation for env in alone]
    rng = np.random.default_rng(0)
    for _ in range(25):
        actions = 0.1 * rng.standard_normal((3, 12))
        result = batch.step(actions)
        steps = [env.step(a) for env, a in zip(alone, actions, strict=True)]
    for i, (env, step) in enumerate(zip(alone, steps, strict=True)):
        assert batch.envs[i].task.episode_randomization == env.task.episode_randomization
        for key in first[i]:
            np.testing.assert_allclose(result.observation[key][i], step.observation[key],
                                       rtol=0, atol=1e-12)


@pytest.mark.parametrize("bad", [
    {"friction_scale": (1.0, 0.5)}, {"kp_scale": (0.0, 1.0)}, {"imu_bias_rad": -0.1},
    {"heightmap_hole_fraction": 1.5}, {"joint_friction_loss_nm": (-0.1, 0.1)},
    {"armature_scale": (1.0,)}, {"nominal_fraction": 1.5}])
def test_bad_ranges_are_refused_with_the_field_named(bad):
    name = next(iter(bad))
    with pytest.raises(ValueError, match=name):
        Randomization(**bad)
    with pytest.raises(ValueError, match=name):
        loco_suite.load("a1", "flat_trot", randomization=bad)


def test_unknown_option_names_the_valid_ones():
    with pytest.raises((TypeError, ValueError), match="friction_scale"):
        loco_suite.load("a1", "flat_trot", randomization={"friction": (0.5, 1.0)})
    assert {f.name for f in dataclasses.fields(Randomization)} >= set(DYNAMICS)


def test_the_draws_are_in_the_gym_reset_info():
    from loco_suite.wrappers.gym_env import GymEnv

    env = GymEnv(loco_suite.load("a1", "flat_trot", seed=0,
                                 randomization={"friction_scale": (0.5, 1.0)}))
    _, info = env.reset(seed=3)
    assert 0.5 <= info["randomization"]["friction_scale"] <= 1.0
    assert GymEnv(loco_suite.load("a1", "flat_trot")).reset(seed=3)[1] == {}


def _replayed(env, steps: int, late_action: int, read_at: int | None = None):
    """Steps `env` with small actions and replays each step's physics on a copy of its
    MjData: the old controls for `late_action` physics steps, then the new ones; returns the
    copy's joint angles after `read_at` physics steps (or the end) of the last step, and the
    env's own state and observation."""
    import mujoco

    model, data = env.physics.model.ptr, env.physics.data.ptr
    twin = mujoco.MjData(model)
    state = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_INTEGRATION))
    addr = env.task.walker.addresses(env.physics)
    env.reset()
    rng = np.random.default_rng(0)
    n = env.task.timing.n_substeps
    for _ in range(steps):
        mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        old_ctrl = data.ctrl.copy()
        timestep = env.step(0.2 * rng.standard_normal(12))
        mujoco.mj_setState(model, twin, state, mujoco.mjtState.mjSTATE_INTEGRATION)
        twin.ctrl[:] = old_ctrl
        seen = None
        for substep in range(n):
            if substep == late_action:
                twin.ctrl[:] = data.ctrl
            if read_at is not None and substep == read_at:
                seen = twin.qpos[addr.qpos].copy()
            mujoco.mj_step(model, twin)
    return twin.qpos.copy(), seen, data.qpos.copy(), timestep.observation


@pytest.mark.parametrize("late", [0, 10, 20])
def test_a_late_action_reaches_the_motors_that_many_physics_steps_in(late):
    env = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=0.0,
                          randomization={"action_latency_steps": (late, late)})
    replayed, _, actual, _ = _replayed(env, 12, late)
    np.testing.assert_array_equal(replayed, actual)
    assert env.task.episode_randomization["action_latency_steps"] == late


def test_observations_are_those_of_that_many_physics_steps_before():
    env = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=0.0,
                          randomization={"observation_latency_steps": (15, 15)})
    _, seen, actual, observation = _replayed(env, 12, 0, read_at=25 - 15)
    np.testing.assert_array_equal(observation[keys.JOINT_ANGLES][-1], seen)
    addr = env.task.walker.addresses(env.physics)
    assert not np.allclose(seen, actual[addr.qpos], atol=1e-6)


def test_latency_longer_than_a_control_step_is_refused():
    with pytest.raises(ValueError, match="action_latency_steps"):
        loco_suite.load("a1", "flat_trot", randomization={"action_latency_steps": (0, 30)})
    with pytest.raises(ValueError, match="observation_latency_steps"):
        Randomization(observation_latency_steps=(5, 2))
