"""`GymVectorEnv`: `gymnasium.make_vec` on the batched stepping, checked against `GymEnv`s."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.vector import NormalizeObservation, RecordEpisodeStatistics

import loco_suite.wrappers.gym_registration as loco_gym
from loco_suite.tasks.base import TimingConfig
from loco_suite.tasks.observations import policy_observation
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory, WorkerError
from loco_suite.wrappers.gym_vector import GymVectorEnv

EPISODE_STEPS = 6
SHORT = TimingConfig(episode_steps=EPISODE_STEPS)
pytestmark = pytest.mark.filterwarnings("ignore:.*infinity:UserWarning")


def gymnasium_s_own(task, num_envs, observation, mode):
    """Gymnasium's `SyncVectorEnv` over one `GymEnv` per sub-env: the reference."""
    def make():
        env = loco_gym.make("a1", task, flatten=observation == "flat", timing=SHORT)
        if observation == "flat":
            return env
        size = policy_observation(env.unwrapped.dm_env.reset().observation).size
        return gymnasium.wrappers.TransformObservation(
            env, lambda obs: policy_observation(obs).astype(np.float32),
            gymnasium.spaces.Box(-np.inf, np.inf, (size,), np.float32))
    return gymnasium.vector.SyncVectorEnv([make] * num_envs, autoreset_mode=mode)


def rollout(envs, seed, actions):
    """(obs, rewards, terminations, truncations, final obs or None per sub-env) per step."""
    first, info = envs.reset(seed=seed)
    assert info == {}
    trace = [(first, None, None, None, None)]
    for action in actions:
        obs, rewards, terminations, truncations, info = envs.step(action)
        finals = info.get("final_obs", np.full(envs.num_envs, None, dtype=object))
        trace.append((obs, rewards, terminations, truncations, finals))
    envs.close()
    return trace


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
@pytest.mark.parametrize(("task", "observation", "workers"), [
    ("flat_trot", "flat", 0), ("stairs_trot", "policy", 2), ("flat_stand", "flat", 0)])
def test_vector_env_steps_as_gymnasium_s_sync_vector_env(task, observation, workers, mode):
    """Observations, rewards, terminations, truncations and final observations equal those
    of Gymnasium's `SyncVectorEnv` over `GymEnv`s in either autoreset mode, across two
    autoresets (batched for the trot tasks, one by one for flat_stand)."""
    num_envs, steps, seed = 3, 2 * EPISODE_STEPS + 3, 40
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.4, 0.4, (steps, num_envs, 12)).astype(np.float32)
    envs = GymVectorEnv("a1", task, num_envs, observation=observation, num_workers=workers,
                        seed=7, autoreset_mode=mode, timing=SHORT)
    assert envs.metadata["autoreset_mode"] == mode
    assert envs.observation_space.shape == (num_envs, envs.single_observation_space.shape[0])
    got = rollout(envs, seed, actions)
    expected = rollout(gymnasium_s_own(task, num_envs, observation, mode), seed, actions)
    for step, (ours, theirs) in enumerate(zip(got, expected, strict=True)):
        np.testing.assert_allclose(ours[0], theirs[0], rtol=1e-5, atol=1e-6, err_msg=step)
        assert ours[0].dtype == np.float32
        if step == 0:
            continue
        np.testing.assert_allclose(ours[1], theirs[1], rtol=1e-5, atol=1e-7, err_msg=step)
        np.testing.assert_array_equal(ours[2], theirs[2], err_msg=step)
        np.testing.assert_array_equal(ours[3], theirs[3], err_msg=step)
        for final, their_final in zip(ours[4], theirs[4], strict=True):
            assert (final is None) == (their_final is None), step
            if final is not None:
                np.testing.assert_allclose(final, their_final, rtol=1e-5, atol=1e-6)
    truncations = np.array([step[3] for step in got[1:]])
    assert truncations.sum() == 2 * num_envs  # two time limits each


def test_make_vec_builds_it_and_gymnasium_s_vector_wrappers_take_it():
    envs = gymnasium.make_vec(loco_gym.env_id("a1", "flat_trot"), num_envs=2, num_workers=0,
                              autoreset_mode="SameStep", timing=SHORT)
    assert isinstance(envs.unwrapped, GymVectorEnv)
    assert envs.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
    assert envs.action_space.shape == (2, 12) and envs.single_observation_space.shape == (277,)
    obs, _ = envs.reset(seed=1)
    again, _ = envs.reset(seed=1)
    np.testing.assert_array_equal(obs, again)
    for _ in range(EPISODE_STEPS):
        _, _, terminated, truncated, info = envs.step(np.zeros((2, 12), np.float32))
    assert truncated.all() and not terminated.any() and info["_final_obs"].all()
    envs.close()
    recorded = RecordEpisodeStatistics(NormalizeObservation(loco_gym.make_vec(
        "a1", "flat_trot", 2, num_workers=0, timing=SHORT)))  # next-step autoreset
    recorded.reset(seed=0)
    returns = np.zeros(2)
    for _ in range(EPISODE_STEPS):
        _, rewards, _, _, info = recorded.step(np.zeros((2, 12), np.float32))
        returns += rewards
    assert info["_episode"].all() and (info["episode"]["l"] == EPISODE_STEPS).all()
    np.testing.assert_allclose(info["episode"]["r"], returns, rtol=1e-5)
    recorded.close()
    sync = loco_gym.make_vec("a1", "flat_stand", 2, vectorization_mode="sync")
    assert not isinstance(sync.unwrapped, GymVectorEnv)
    sync.close()


def test_bad_input_names_the_choices():
    with pytest.raises(ValueError, match=r"observation must be one of \['flat', 'policy'\]"):
        GymVectorEnv("a1", "flat_trot", 2, observation="pixels", num_workers=0)
    with pytest.raises(ValueError, match=r"unknown task 'stair_trot' .* valid tasks: \['curr"):
        GymVectorEnv("a1", "stair_trot", 2)
    with pytest.raises(ValueError, match=r"autoreset_mode must be one of \['NextStep', 'Same"):
        GymVectorEnv("a1", "flat_trot", 2, autoreset_mode=AutoresetMode.DISABLED)
    stand = TaskFactory("a1", "flat_stand")
    with pytest.raises(ValueError, match=r"autoreset must be one of \('same_step', 'next_st"):
        BatchedEnv(stand, 2, num_workers=0, autoreset="never")
    with pytest.raises(ValueError, match='final_observations is for autoreset="same_step"'):
        BatchedEnv(stand, 2, num_workers=0, autoreset="next_step", final_observations=True)
    with pytest.raises(ValueError, match="num_envs must be a positive integer"):
        GymVectorEnv("a1", "flat_trot", 2.0, num_workers=0)
    with pytest.raises(ValueError, match='vectorization_mode="sync"'):
        loco_gym.make_vec("a1", "flat_trot", 2, flatten=False)
    with pytest.raises(WorkerError, match='observation="policy" needs a locomotion task'):
        GymVectorEnv("a1", "flat_stand", 2, observation="policy", num_workers=1)
    envs = GymVectorEnv("a1", "flat_trot", 2, num_workers=0, timing=SHORT)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 12\)"):
        envs.step(np.zeros(12))
    with pytest.raises(ValueError, match="reset takes no options"):
        envs.reset(options={"level": 3})
    with pytest.raises(ValueError, match=r"seed must be None or an integer in \[0, 2\*\*32"):
        envs.reset(seed=-1)
    envs.close()
