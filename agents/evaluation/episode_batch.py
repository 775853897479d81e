"""Evaluation episodes run: one, or several that differ only in their seed, as one
LocomotionBatch. The policy is asked row by row (a batched float32 forward pass rounds
differently), so a batch's episodes are each one's alone to the last digit.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence

import numpy as np

from agents.evaluation.rollout import (
    EpisodeRecorder,
    EpisodeSpec,
    PolicyFn,
    Trace,
    build_env,
    for_policy,
)
from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks.actions import NUM_JOINTS
from loco_suite.tasks.observations import COMMAND, FOOT_CONTACTS, REFERENCE_CONTACTS
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

OnStep = Callable[[LocoEnvironment, np.ndarray], None]
COMMAND_FREQUENCY, COMMAND_SPEED = 0, 1
"""Columns of the command observation: gait frequency (Hz) and speed (m/s)."""


def batch_key(spec: EpisodeSpec) -> EpisodeSpec:
    """Specs with equal keys build alike envs (all but the seed equal) and can share a batch."""
    return dataclasses.replace(spec, seed=0)


def batch_groups(specs: Sequence[EpisodeSpec], workers: int) -> list[list[int]]:
    """Indices of `specs` in chunks that may share a batch, each at most half a worker's share
    of all specs (so the chunks keep every worker busy)."""
    groups: list[tuple[EpisodeSpec, list[int]]] = []
    for i, spec in enumerate(specs):
        key = batch_key(spec)
        for other, members in groups:
            if other == key:
                members.append(i)
                break
        else:
            groups.append((key, [i]))
    size = max(1, math.ceil(len(specs) / (2 * max(workers, 1))))
    return [members[start:start + size] for _, members in groups
            for start in range(0, len(members), size)]


def batch_actions(policy: PolicyFn, observation: Mapping[str, np.ndarray],
                  rows: Sequence[int]) -> np.ndarray:
    """(n, 12) actions: the policy on each of `rows`' observation dicts, zeros for the others
    (finished episodes, which step on unrecorded)."""
    actions = np.zeros((len(observation[COMMAND]), NUM_JOINTS))
    for i in rows:
        actions[i] = policy({key: value[i] for key, value in observation.items()})
    return actions


def run_episodes(specs: Sequence[EpisodeSpec], policy: PolicyFn,
                 on_step: OnStep | None = None) -> list[Trace]:
    """Traces of ``specs`` (equal `batch_key`), stepped as one LocomotionBatch;
    ``on_step(env, ref_row)`` after each recorded step of each episode."""
    specs = [for_policy(spec, policy) for spec in specs]
    key = batch_key(specs[0])
    if any(batch_key(spec) != key for spec in specs):
        raise ValueError("run_episodes needs specs that differ only in their seed")
    built = [build_env(spec) for spec in specs]
    batch = LocomotionBatch([env for env, _, _ in built])
    recorders = [EpisodeRecorder(spec, env, triggers)
                 for spec, (env, _, triggers) in zip(specs, built, strict=True)]
    max_steps = np.array([steps for _, steps, _ in built])
    active = np.ones(len(specs), bool)
    observation = batch.observation  # the batch's buffers: updated in place by each step
    for k in range(int(max_steps.max())):
        rows = np.flatnonzero(active)
        refs = observation[REFERENCE_CONTACTS][:, 0]  # the recorder copies its row
        if on_step is not None:  # which reads it after the step has overwritten the buffer
            refs = refs.copy()
        for i in rows:
            command = observation[COMMAND][i]
            recorders[i].before_step(refs[i], command[COMMAND_SPEED], command[COMMAND_FREQUENCY])
        result = batch.step(batch_actions(policy, observation, rows))
        for i in rows:
            recorder = recorders[i]
            if result.diverged[i]:
                recorder.fell, active[i] = True, False
                continue
            recorder.after_step(observation[FOOT_CONTACTS][i].copy(),
                                batch.ground_fraction[i].copy())
            if on_step is not None:
                on_step(built[i][0], refs[i])
            if result.last[i]:
                recorder.fell, active[i] = bool(result.discount[i] == 0.0), False
            elif recorder.course_done() or k + 1 >= max_steps[i]:
                active[i] = False
        if not active.any():
            break
    return [recorder.trace() for recorder in recorders]


def run_episode(spec: EpisodeSpec, policy: PolicyFn, on_step: OnStep | None = None) -> Trace:
    """Run one episode of ``spec`` with ``policy`` (a batch of one)."""
    return run_episodes([spec], policy, on_step)[0]
