"""Evaluation episodes stepped as one LocomotionBatch record what one-by-one episodes do."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from agents.evaluation.episode_batch import (
    batch_actions,
    batch_groups,
    run_episode,
    run_episodes,
)
from agents.evaluation.rollout import EpisodeSpec, ZeroPolicy, load_policy
from agents.evaluation.runner import Runner
from loco_suite.tasks.observations import IMU, JOINT_ANGLES

ARRAYS = ("x", "y", "vx", "yaw", "speed_cmd", "freq_cmd", "ref", "contact", "ground_fraction",
          "foot_x", "foot_z", "foot_clearance")


def lean_policy(observation):
    """A deterministic policy of the observation with no `vectors`: rows are asked one by one."""
    return 0.4 * np.tanh(3.0 * np.asarray(observation[JOINT_ANGLES])[-1])


def assert_same_traces(batched, alone):
    for a, b in zip(batched, alone, strict=True):
        assert a.spec == b.spec and a.steps == b.steps
        for key in ARRAYS:
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
        assert a.fell == b.fell and a.launch_steps == b.launch_steps
        assert a.obstacle_intervals == b.obstacle_intervals and a.limits == b.limits


@pytest.mark.parametrize("policy", [ZeroPolicy(), lean_policy, "agents/pretrained/trot",
                                    "agents/pretrained/trot_rear"])
def test_batched_episodes_equal_one_by_one(policy):
    """Three seeds of the scheduled thrown-cube hurdle course (a cube before each hurdle, each
    seed its own triggers) and of a scheduled platform course, the shipped policy among the
    policies: every recorded array, the launches, the falls and the joint-limit checks equal
    `run_episode`'s, bit for bit."""
    policy = load_policy(policy)
    for base in (EpisodeSpec(task="hurdles_trot", schedule=True, throw_before_m=(0.0, 0.4),
                             episode_steps=120),
                 EpisodeSpec(task="platforms_trot", schedule=True, episode_steps=50)):
        specs = [dataclasses.replace(base, seed=seed) for seed in (0, 1, 2)]
        assert_same_traces(run_episodes(specs, policy),
                           [run_episode(spec, policy) for spec in specs])


def tipping_policy(observation):
    """Legs splayed, front-left hip pushed by the roll: the robot tips over within ~40 steps,
    a step or two apart from seed to seed."""
    roll = np.asarray(observation[IMU])[-1][0]
    action = np.zeros(12)
    action[[1, 4, 7, 10]], action[[2, 5, 8, 11]] = 0.5, -0.5
    action[[0, 6]], action[[3, 9]] = 0.5 + 5.0 * roll, -0.5
    return action


def test_batched_episodes_end_each_on_its_own():
    """Episodes that fall at different steps end where `run_episode` ends them (a fall), while
    the rest of the batch steps on."""
    specs = [EpisodeSpec(task="flat_trot", seed=seed, episode_steps=120) for seed in range(4)]
    traces = run_episodes(specs, tipping_policy)
    assert all(t.fell for t in traces) and len({t.steps for t in traces}) > 1
    assert max(t.steps for t in traces) < 120
    assert_same_traces(traces, [run_episode(spec, tipping_policy) for spec in specs])


def test_runner_batched_keeps_order_and_results():
    specs = [EpisodeSpec(task="flat_trot", seed=s, episode_steps=30, speed_mps=v)
             for v in (0.4, 0.8) for s in (0, 1)]
    specs = [specs[0], specs[2], specs[1], specs[3]]  # groups interleaved
    with Runner("zero", workers=1, progress=False, batched=True) as runner:
        batched = runner.run(specs)
    with Runner("zero", workers=1, progress=False, batched=False) as runner:
        alone = runner.run(specs)
    assert_same_traces(batched, alone)


def test_batch_groups_and_refusals():
    a = [EpisodeSpec(task="flat_trot", seed=s) for s in range(5)]
    b = [EpisodeSpec(task="stairs_trot", seed=s) for s in range(3)]
    specs = [a[0], b[0], a[1], a[2], b[1], a[3], a[4], b[2]]
    # 8 specs, 2 workers: chunks of at most 2, each from one group, every index once
    chunks = batch_groups(specs, workers=2)
    assert sorted(i for chunk in chunks for i in chunk) == list(range(8))
    assert all(len(chunk) <= 2 and len({specs[i].task for i in chunk}) == 1 for chunk in chunks)
    assert batch_groups(specs, workers=1) == [[0, 2, 3, 5], [6], [1, 4, 7]]
    with pytest.raises(ValueError, match="differ only in their seed"):
        run_episodes([a[0], b[0]], ZeroPolicy())
    observation = {"command": np.zeros((3, 5)), JOINT_ANGLES: np.zeros((3, 5, 12))}
    actions = batch_actions(lambda obs: np.ones(12), observation, rows=[0, 2])
    np.testing.assert_array_equal(actions.sum(axis=1), [12.0, 0.0, 12.0])
