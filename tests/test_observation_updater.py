"""`ControlStepUpdater`: the observation of a default env is a copy of its step's buffers;
enabling another observable, or buffering one, takes composer's own semantics."""

import numpy as np

import loco_suite

STEPS = 6


def _rollout(configure=None) -> tuple[object, list[dict[str, np.ndarray]]]:
    env = loco_suite.load("a1", "flat_trot", seed=3)
    if configure is not None:
        configure(env.task.observables)
    observations = [env.reset().observation]
    pose = env.physics.bind(env.task.walker.observable_joints).qpos.copy()
    rng = np.random.default_rng(0)
    for _ in range(STEPS):
        observations.append(env.step(pose + rng.normal(0.0, 0.1, 12)).observation)
    return env, observations


def test_default_observation_is_a_copy_of_the_steps_rows():
    env, observations = _rollout()
    assert env._observation_updater._direct
    last = observations[-1]
    for key, buffer in env.task.step.observations.items():
        np.testing.assert_array_equal(last[key], buffer[0])
    last["imu"][:] = 99.0
    assert not np.any(env.task.step.observations["imu"] == 99.0)


def test_another_enabled_observable_keeps_the_same_values():
    _, direct = _rollout()

    def enable_joint_velocities(observables):
        observables["a1/joints_vel"].enabled = True

    env, mixed = _rollout(enable_joint_velocities)
    assert not env._observation_updater._direct
    for ours, theirs in zip(direct, mixed, strict=True):
        assert list(theirs) == list(ours) + ["a1/joints_vel"]
        for key, value in ours.items():
            np.testing.assert_array_equal(theirs[key], value)
    np.testing.assert_array_equal(mixed[-1]["a1/joints_vel"],
                                  env.physics.bind(env.task.walker.observable_joints).qvel)


def test_a_buffered_task_observable_stacks_its_last_values():
    _, direct = _rollout()

    def buffer_command(observables):
        observables["target_displacement"].buffer_size = 2

    env, buffered = _rollout(buffer_command)
    assert not env._observation_updater._direct
    np.testing.assert_array_equal(buffered[-1]["target_displacement"],
                                  [direct[-2]["target_displacement"],
                                   direct[-1]["target_displacement"]])
