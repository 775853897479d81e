"""`BatchedEnv` (worker processes over shared memory) and the rsl-rl adapter.

The factories below live in this module: the forkserver workers import it by name to
unpickle them (pytest puts tests/ on sys.path, which the workers inherit).
"""

import copy
import dataclasses
import multiprocessing as mp
import os
import signal
import time

import dm_env
import numpy as np
import pytest

from loco_suite.tasks.base import TimingConfig
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory, WorkerError, flatten_observation

EPISODE = 5
STAND = TaskFactory("a1", "flat_stand", {"timing": TimingConfig(episode_steps=EPISODE)})


def seed_probe_observation_fn(observation, envs):
    """Default group plus a draw from each sub-env's random state (shows how it was seeded)."""
    return {"policy": flatten_observation(observation),
            "probe": [[env.random_state.uniform()] for env in envs]}


def reward_info_fn(step):
    return {"Metrics/reward": step.reward}


class FaultyEnv:
    """A flat_stand env whose step raises, hangs or ends the episode as a fall at step k."""

    def __init__(self, env, mode: str, k: int) -> None:
        self._env, self._mode, self._k, self._steps = env, mode, k, 0

    def __getattr__(self, name):
        return getattr(self._env, name)

    def reset(self):
        self._steps = 0
        return self._env.reset()

    def step(self, action):
        self._steps += 1
        timestep = self._env.step(action)
        if self._steps == self._k:
            if self._mode == "raise":
                raise RuntimeError(f"boom at step {self._k}")
            if self._mode == "hang":
                time.sleep(3600)
            return timestep._replace(step_type=dm_env.StepType.LAST, discount=0.0)
        return timestep


@dataclasses.dataclass(frozen=True)
class FaultyFactory:
    """Sub-env `index` is a `FaultyEnv`; the others are plain flat_stand envs."""

    mode: str
    index: int = 0
    k: int = 3

    def __call__(self, index, seed):
        env = STAND(index, seed)
        return FaultyEnv(env, self.mode, self.k) if index == self.index else env


def random_actions(steps, num_envs, seed=0):
    return np.random.default_rng(seed).uniform(-0.5, 0.5, (steps, num_envs, 12))


def our_segments():
    return {name for name in os.listdir("/dev/shm") if name.startswith(f"loco_{os.getpid()}_")}


def workers():
    return {p.name: p for p in mp.active_children() if p.name.startswith("BatchedEnv-worker")}


def test_shapes_and_dtypes():
    with BatchedEnv(STAND, 3, num_workers=2) as env:
        assert env.num_workers == 2 and env.num_actions == 12
        assert env.observation_sizes == {"policy": 36} and env.max_episode_steps == EPISODE
        np.testing.assert_array_equal(env.action_low, np.full(12, -0.5))
        obs, rewards, dones, infos = env.step(np.zeros((3, 12)))
        assert obs["policy"].shape == (3, 36) and obs["policy"].dtype == np.float32
        assert rewards.shape == (3,) and rewards.dtype == np.float32
        assert dones.dtype == bool and infos["time_outs"].dtype == bool and infos["log"] == {}


def test_auto_reset_time_outs_truncate_and_episode_infos():
    with BatchedEnv(STAND, 3, num_workers=1, info_fn=reward_info_fn) as env:
        first = env.observations["policy"]
        rewards = []
        for step in range(1, EPISODE + 1):
            truncate = np.array([step == 2, False, False])
            obs, reward, dones, infos = env.step(np.zeros((3, 12)), truncate)
            rewards.append(reward)
            if step == 2:  # sub-env 0 truncated on request
                np.testing.assert_array_equal(dones, [True, False, False])
                np.testing.assert_array_equal(infos["time_outs"], dones)
                assert infos["log"]["Metrics/reward"] == pytest.approx(np.mean(rewards, 0)[0])
            elif step < EPISODE:
                assert not dones.any() and infos["log"] == {}
        np.testing.assert_array_equal(dones, [False, True, True])  # the time limit
        np.testing.assert_array_equal(infos["time_outs"], dones)
        assert infos["log"]["Metrics/reward"] == pytest.approx(np.mean(rewards, 0)[1])
        np.testing.assert_array_equal(obs["policy"][1:], first[1:])  # new episodes' first obs
        for _ in range(2):
            _, _, dones, _ = env.step(np.zeros((3, 12)))
        np.testing.assert_array_equal(dones, [True, False, False])  # 2 + EPISODE steps


def test_fall_is_done_but_not_time_out():
    with BatchedEnv(FaultyFactory("fall", index=1, k=2), 2, num_workers=2) as env:
        env.step(np.zeros((2, 12)))
        _, _, dones, infos = env.step(np.zeros((2, 12)))
        np.testing.assert_array_equal(dones, [False, True])
        assert not infos["time_outs"].any()


def run(num_workers, seed=0, steps=2 * EPISODE + 2, pause_s=0.0, **kwargs):
    with BatchedEnv(STAND, 4, seed=seed, num_workers=num_workers,
                    observation_fn=seed_probe_observation_fn, **kwargs) as env:
        trace = [env.observations]
        for actions in random_actions(steps, 4):
            trace.append(env.step(actions)[:3])
            time.sleep(pause_s)
        return trace


def test_results_depend_on_the_seed_not_on_the_worker_count():
    one, two, inline = run(1), run(2), run(0)
    np.testing.assert_equal(one, two)
    np.testing.assert_equal(one, inline)
    probes = one[0]["probe"][:, 0]
    assert len(set(probes)) == 4  # sub-env i has seed + i
    assert probes[1] == run(0, seed=1, steps=0)[0]["probe"][0, 0]


def test_results_do_not_depend_on_how_long_the_workers_poll():
    """Workers that block at once, and workers whose 10 ms of polling runs out between steps
    (40 ms apart) before they block, step the same as the default."""
    default = run(2, steps=EPISODE + 1)
    np.testing.assert_equal(run(2, steps=EPISODE + 1, worker_spin_s=0.0), default)
    np.testing.assert_equal(run(2, steps=EPISODE + 1, pause_s=0.04, worker_spin_s=0.01),
                            default)


@pytest.mark.parametrize("spin_s", [-0.001, 2.0, float("nan"), "0.01", None])
def test_worker_spin_out_of_range_is_refused(spin_s):
    with pytest.raises(ValueError, match=r"worker_spin_s must be a number of seconds in \[0, 1\]"):
        BatchedEnv(STAND, 2, num_workers=1, worker_spin_s=spin_s)


def test_await_command_returns_on_a_message_or_after_its_spin():
    import loco_suite.wrappers.batch_worker as batch_worker

    parent, child = mp.Pipe()
    start = time.monotonic()
    batch_worker.await_command(child, 0.05)  # nothing comes: returns after its 50 ms
    assert 0.05 <= time.monotonic() - start < 1.0 and not child.poll()
    parent.send(("step", None))
    start = time.monotonic()
    batch_worker.await_command(child, 10.0)  # a message is waiting: returns at once
    assert time.monotonic() - start < 0.5 and child.recv() == ("step", None)
    parent.close()
    batch_worker.await_command(child, 10.0)  # the parent is gone: EOF is readable, no spin
    with pytest.raises(EOFError):
        child.recv()


def test_worker_exception_is_reported_with_its_traceback():
    with BatchedEnv(FaultyFactory("raise", index=3), 4, num_workers=2) as env:
        assert len(workers()) == 2
        env.step(np.zeros((4, 12)))
        env.step(np.zeros((4, 12)))
        with pytest.raises(WorkerError, match="boom at step 3") as error:
            env.step(np.zeros((4, 12)))
        assert error.value.worker == 1 and "RuntimeError: boom" in error.value.traceback
        with pytest.raises(RuntimeError, match="closed"):
            env.step(np.zeros((4, 12)))
    assert not our_segments() and not workers()


def test_killed_worker_is_detected_quickly():
    env = BatchedEnv(STAND, 2, num_workers=2)
    os.kill(workers()["BatchedEnv-worker-0"].pid, signal.SIGKILL)
    start = time.monotonic()
    with pytest.raises(WorkerError, match="worker 0 died"):
        env.step(np.zeros((2, 12)))
    assert time.monotonic() - start < 5.0
    assert not our_segments() and not workers()
    env.close()  # idempotent


def test_hung_worker_times_out_and_is_killed():
    env = BatchedEnv(FaultyFactory("hang", k=1), 2, num_workers=2, step_timeout_s=1.0)
    start = time.monotonic()
    with pytest.raises(WorkerError, match="did not answer within 1 s"):
        env.step(np.zeros((2, 12)))
    assert time.monotonic() - start < 10.0
    assert not workers()


def test_a_suspended_job_is_not_a_hung_worker(monkeypatch):
    """Suspending the whole job (Ctrl-Z, SIGSTOP) for longer than the step timeout and
    resuming it: the time this process stood still does not count against the workers (here
    its clock jumps 100 s during one wait of each step), while a truly hung worker still
    times out."""
    import loco_suite.wrappers.batched as batched

    env = BatchedEnv(STAND, 2, num_workers=2, step_timeout_s=5.0)
    offset, readings = [0.0], [0]

    def suspended_clock():
        readings[0] += 1
        if readings[0] % 2 == 0:  # the end of a wait: 100 s later, as after a suspension
            offset[0] += 100.0
        return time.monotonic() + offset[0]

    monkeypatch.setattr(batched, "_clock", suspended_clock)
    for _ in range(3):
        env.step(np.zeros((2, 12)))
    env.close()
    hung = BatchedEnv(FaultyFactory("hang", k=1), 2, num_workers=2, step_timeout_s=1.0)
    with pytest.raises(WorkerError, match="did not answer within 1 s"):
        hung.step(np.zeros((2, 12)))
    assert not workers()


def test_in_process_mode_raises_the_original_exception():
    env = BatchedEnv(FaultyFactory("raise", k=1), 2, num_workers=0)
    with pytest.raises(RuntimeError, match="boom"):
        env.step(np.zeros((2, 12)))
    env.close()
    env.close()


TRAIN_CFG = {
    "num_steps_per_env": 8, "save_interval": 50, "check_for_nan": True,
    "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
    "actor": {"class_name": "MLPModel", "hidden_dims": [16], "activation": "elu",
              "obs_normalization": True,
              "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": 1.0,
                                   "std_type": "scalar"}},
    "critic": {"class_name": "MLPModel", "hidden_dims": [16], "activation": "elu",
               "obs_normalization": True},
    "algorithm": {"class_name": "PPO", "learning_rate": 1e-3, "num_learning_epochs": 1,
                  "num_mini_batches": 2, "clip_param": 0.2, "gamma": 0.99, "lam": 0.95,
                  "value_loss_coef": 1.0, "entropy_coef": 0.01, "max_grad_norm": 1.0,
                  "schedule": "adaptive", "desired_kl": 0.01},
}


def test_rsl_rl_adapter_trains_two_iterations():
    os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")
    torch = pytest.importorskip("torch")
    from rsl_rl.runners import OnPolicyRunner

    from agents.vec_env import RslRlVecEnv

    with BatchedEnv(STAND, 4, num_workers=2, info_fn=reward_info_fn) as batched:
        env = RslRlVecEnv(batched)
        assert (env.num_envs, env.num_actions, env.max_episode_length) == (4, 12, EPISODE)
        env.episode_length_buf = torch.tensor([EPISODE - 1, 0, 0, 0])  # honoured: ends env 0
        obs, rewards, dones, extras = env.step(torch.full((4, 12), float("nan")))
        assert dones.tolist() == [1, 0, 0, 0] and extras["time_outs"].tolist() == [1, 0, 0, 0]
        assert obs["policy"].shape == (4, 36) and torch.isfinite(rewards).all()
        assert env.episode_length_buf.tolist() == [0, 1, 1, 1]
        np.testing.assert_array_equal(env.get_observations()["policy"].numpy(),
                                      batched.observations["policy"])

        runner = OnPolicyRunner(env, copy.deepcopy(TRAIN_CFG), log_dir=None, device="cpu")
        runner.learn(2, init_at_random_ep_len=True)
        assert runner.current_learning_iteration == 1
        assert ((env.episode_length_buf >= 0) & (env.episode_length_buf < EPISODE)).all()
