"""`GymVectorEnv`: `gymnasium.make_vec` on the batched stepping, checked against `GymEnv`s."""

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode
from gymnasium.wrappers.vector import RecordEpisodeStatistics

import loco_suite.gym as loco_gym
from loco_suite.tasks.base import TimingConfig
from loco_suite.tasks.observations import policy_observation
from loco_suite.wrappers.batched import WorkerError
from loco_suite.wrappers.gym_vector import GymVectorEnv

EPISODE_STEPS = 6
SHORT = TimingConfig(episode_steps=EPISODE_STEPS)
pytestmark = pytest.mark.filterwarnings("ignore:.*infinity:UserWarning")


def single_rollout(task, seed, actions, observation):
    """What one `GymEnv` gives for `actions` (steps, 12) from `reset(seed=seed)`, with the
    same-step autoreset done by hand: (obs, reward, terminated, truncated, final obs | None)."""
    env = loco_gym.make("a1", task, flatten=observation == "flat", timing=SHORT)

    def vector(obs):
        return obs if observation == "flat" else policy_observation(obs).astype(np.float32)

    first, _ = env.reset(seed=seed)
    trace = [vector(first)]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        final = None
        if terminated or truncated:
            final = vector(obs)
            obs, _ = env.reset()
        trace.append((vector(obs), reward, terminated, truncated, final))
    env.close()
    return trace


@pytest.mark.parametrize(("task", "observation", "workers"), [
    ("flat_trot", "flat", 0), ("stairs_trot", "policy", 2), ("flat_stand", "flat", 0)])
def test_vector_env_steps_as_gym_envs_one_by_one(task, observation, workers):
    """Observations, rewards, terminations, truncations and final observations equal those
    of one `GymEnv` per sub-env (batched for the trot tasks, one by one for flat_stand),
    across two autoresets."""
    num_envs, steps, seed = 3, 2 * EPISODE_STEPS + 2, 40
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.4, 0.4, (steps, num_envs, 12)).astype(np.float32)
    envs = GymVectorEnv("a1", task, num_envs, observation=observation, num_workers=workers,
                        seed=7, timing=SHORT)
    assert envs.observation_space.shape == (num_envs, envs.single_observation_space.shape[0])
    first, info = envs.reset(seed=seed)
    assert info == {} and first.dtype == np.float32
    got = [first]
    for action in actions:
        obs, reward, terminated, truncated, info = envs.step(action)
        finals = info.get("final_obs", np.full(num_envs, None, dtype=object))
        got.append((obs, reward, terminated, truncated, finals))
    envs.close()
    for i in range(num_envs):
        expected = single_rollout(task, seed + i, actions[:, i], observation)
        np.testing.assert_allclose(got[0][i], expected[0], rtol=1e-5, atol=1e-6)
        for step, (vector, single) in enumerate(zip(got[1:], expected[1:], strict=True)):
            obs, reward, terminated, truncated, finals = vector
            np.testing.assert_allclose(obs[i], single[0], rtol=1e-5, atol=1e-6)
            np.testing.assert_allclose(reward[i], single[1], rtol=1e-5, atol=1e-7)
            assert (terminated[i], truncated[i]) == (single[2], single[3]), step
            if single[4] is None:
                assert finals[i] is None
            else:
                np.testing.assert_allclose(finals[i], single[4], rtol=1e-5, atol=1e-6)
    truncations = [step[3] for step in got[1:]]
    assert np.sum(truncations) == 2 * num_envs  # two time limits each, ended same step


def test_make_vec_builds_it_with_same_step_autoreset_and_gymnasium_s_episode_statistics():
    envs = gymnasium.make_vec(loco_gym.env_id("a1", "flat_trot"), num_envs=2, num_workers=0,
                              timing=SHORT)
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
    recorded = RecordEpisodeStatistics(loco_gym.make_vec("a1", "flat_trot", 2, num_workers=0,
                                                         timing=SHORT))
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
