"""`GymEnv` and the `loco_suite/...` Gymnasium ids."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import loco_suite
import loco_suite.wrappers.gym_registration as loco_gym
from loco_suite.tasks.base import TimingConfig
from loco_suite.tasks.observation_layout import one_world
from loco_suite.wrappers.batched import default_observation_fn
from loco_suite.wrappers.gym_env import GymEnv

SHORT = TimingConfig(episode_steps=5)
pytestmark = pytest.mark.filterwarnings("ignore:.*infinity:UserWarning")


def test_every_task_has_a_camel_case_id():
    assert loco_gym.env_id("a1", "flat_stand") == "loco_suite/A1-FlatStand-v0"
    assert tuple(loco_gym.env_id(r, t) for r, t in loco_suite.ALL_TASKS) == loco_gym.ENV_IDS
    assert all(gym_id in gymnasium.registry for gym_id in loco_gym.ENV_IDS)


@pytest.mark.parametrize(("robot", "task"), loco_suite.ALL_TASKS)
def test_check_env_with_render(robot, task):
    env = loco_gym.make(robot, task, render_mode="rgb_array", render_height=48, render_width=64)
    check_env(env.unwrapped)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8
    env.close()


def test_flattened_observation_is_the_default_policy_group():
    env = loco_gym.make("a1", "flat_stand", flatten=True)
    check_env(env.unwrapped, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    dm = loco_suite.load("a1", "flat_stand", seed=0)
    expected = default_observation_fn(one_world(dm.reset().observation), [dm])["policy"][0]
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    np.testing.assert_array_equal(obs, expected)


def test_spaces_follow_the_specs():
    dm = loco_suite.load("a1", "flat_stand")
    env = GymEnv(dm)
    spec = dm.action_spec()
    np.testing.assert_array_equal(env.action_space.low, np.broadcast_to(spec.minimum, spec.shape))
    assert env.action_space.dtype == np.float32
    assert set(env.observation_space.spaces) == set(dm.observation_spec())
    assert env.render() is None  # no render_mode
    with pytest.raises(ValueError, match="render_mode"):
        GymEnv(dm, render_mode="human")


def test_time_limit_is_truncation():
    env = loco_gym.make("a1", "flat_stand", timing=SHORT)
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape, np.float32)
    for _ in range(4):
        _, _, terminated, truncated, info = env.step(action)
        assert not terminated and not truncated and info["discount"] == 1.0
    _, _, terminated, truncated, _ = env.step(action)
    assert truncated and not terminated
    with pytest.raises(RuntimeError, match="reset"):
        env.unwrapped.step(action)


def test_fall_is_termination():
    env = GymEnv(loco_suite.load("a1", "flat_stand", timing=SHORT))
    env.reset(seed=0)
    dm = env.dm_env
    dm.task.walker.set_pose(dm.physics, quaternion=(0.0, 1.0, 0.0, 0.0))  # upside down
    _, _, terminated, truncated, info = env.step(np.zeros(12, np.float32))
    assert terminated and not truncated and info["discount"] == 0.0


def rollout(env, seed, steps=8):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    trace = [obs]
    for _ in range(steps):
        obs, reward, *_ = env.step(rng.uniform(-0.5, 0.5, env.action_space.shape))
        trace.append((obs, reward))
    return trace


@pytest.mark.parametrize(("robot", "task"), loco_suite.ALL_TASKS)
def test_same_seed_same_rollout(robot, task):
    env = loco_gym.make(robot, task, flatten=True)
    first = rollout(env, seed=5)
    rollout(env, seed=9)  # moves the random stream on
    again = rollout(env, seed=5)
    fresh = rollout(loco_gym.make(robot, task, flatten=True, seed=1), seed=5)
    for a, b, c in zip(first, again, fresh, strict=True):
        np.testing.assert_equal(a, b)
        np.testing.assert_equal(a, c)
