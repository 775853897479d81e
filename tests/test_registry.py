"""`load()`, the registry, and the flat_stand environment."""

import sys

import numpy as np
import pytest

import loco_suite


def test_import_does_not_pull_torch():
    assert "torch" not in sys.modules or "agents" in " ".join(sys.modules)


def test_all_tasks_lists_flat_stand():
    assert ("a1", "flat_stand") in loco_suite.ALL_TASKS


def test_unknown_names_raise_naming_the_choices():
    with pytest.raises(ValueError, match="flat_stand"):
        loco_suite.load("a1", "nope")
    with pytest.raises(ValueError, match="a1"):
        loco_suite.load("spot", "flat_stand")
    with pytest.raises(TypeError, match="target_height_m"):
        loco_suite.load("a1", "flat_stand", not_a_keyword=1)


def test_nested_config_overrides_take_mappings():
    env = loco_suite.load("a1", "flat_trot", reward={"overshoot_penalty": 0.5, "w_contact": 1.0})
    reward = env.task.config.reward
    assert (reward.overshoot_penalty, reward.w_contact, reward.w_velocity) == (0.5, 1.0, 1.0)
    with pytest.raises(TypeError, match="overshoot_penalty"):
        loco_suite.load("a1", "flat_trot", reward={"overshoot_penalties": 0.5})



def test_optional_config_built_from_a_mapping():
    """A mapping for a None-valued dataclass field (JSON task kwargs) builds that dataclass."""
    from loco_suite.tasks.perturbations import ThrownObjectConfig

    env = loco_suite.load("a1", "curriculum_trot",
                          thrown_objects={"trigger_time_s": (4.0, 10.0), "mass_kg": 2.0})
    assert env.task.config.thrown_objects == ThrownObjectConfig(trigger_time_s=(4.0, 10.0),
                                                                mass_kg=2.0)
    with pytest.raises(TypeError, match="trigger_time_s"):
        loco_suite.load("a1", "flat_trot", thrown_objects={"trigger_times": (4.0,)})


def rollout(env, steps, seed):
    rng = np.random.default_rng(seed)
    spec = env.action_spec()
    timestep = env.reset()
    observations, rewards = [timestep.observation], []
    for _ in range(steps):
        timestep = env.step(rng.uniform(spec.minimum, spec.maximum))
        observations.append(timestep.observation)
        rewards.append(timestep.reward)
        if timestep.last():
            break
    return observations, rewards


def test_flat_stand_full_episode():
    env = loco_suite.load("a1", "flat_stand", seed=0)
    spec = env.action_spec()
    timestep = env.reset()
    steps = 0
    while not timestep.last():
        timestep = env.step(np.zeros(spec.shape))
        assert 0.0 <= timestep.reward <= 1.0
        steps += 1
    assert steps == 1000
    assert timestep.reward > 0.9  # standing still at the nominal height


def test_same_seed_same_rollout():
    obs_a, rew_a = rollout(loco_suite.load("a1", "flat_stand", seed=3), 100, seed=1)
    obs_b, rew_b = rollout(loco_suite.load("a1", "flat_stand", seed=3), 100, seed=1)
    assert rew_a == rew_b
    for a, b in zip(obs_a, obs_b, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])


@pytest.mark.parametrize("robot_task", loco_suite.ALL_TASKS)
def test_every_task_is_deterministic_per_seed(robot_task):
    robot, task = robot_task
    obs_a, rew_a = rollout(loco_suite.load(robot, task, seed=11), 30, seed=2)
    obs_b, rew_b = rollout(loco_suite.load(robot, task, seed=11), 30, seed=2)
    obs_c, _ = rollout(loco_suite.load(robot, task, seed=12), 30, seed=2)
    assert rew_a == rew_b
    for a, b in zip(obs_a, obs_b, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key])
    if robot_task in loco_suite.tasks_with_tag("locomotion"):  # flat_stand has no randomness
        pairs = zip(obs_a, obs_c, strict=False)  # episodes may end at different steps
        assert any(not np.array_equal(a[k], c[k]) for a, c in pairs for k in a)
