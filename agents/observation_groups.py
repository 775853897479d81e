"""Observation groups and per-step log values for training (picklable module functions).

"policy": the paper's 268-vector with the raw heightmap (then any rear heightmap's readings);
"privileged": what the critic adds (paper: none): foot contacts, ground fractions, command.
"""

from __future__ import annotations

from collections.abc import Mapping

import dm_env
import numpy as np

from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks import observations as keys
from loco_suite.tasks.observations import policy_observation
from loco_suite.wrappers.env_groups import BatchFunctions
from loco_suite.wrappers.locomotion_batch import BatchStep, LocomotionBatch

POLICY_HEIGHTMAP_START = layout.proprioceptive_size()
"""Index of the raw heightmap's first entry in the "policy" vector (76): the encoder's split."""


def policy_and_privileged(observation: Mapping[str, np.ndarray], env: dm_env.Environment
                          ) -> dict[str, np.ndarray]:
    """{"policy": (268,), or (332,) / (380,) with a rear heightmap, "privileged": (13,)}."""
    sources = {**observation, keys.GROUND_FRACTION: env.task.ground_fraction}
    privileged = np.concatenate([np.asarray(sources[f.key], float)
                                 for f in layout.PRIVILEGED_OBSERVATION])
    return {"policy": policy_observation(observation), "privileged": privileged}


def policy_and_privileged_batch(batch: LocomotionBatch) -> dict[str, np.ndarray]:
    """`policy_and_privileged` of every sub-env of a `LocomotionBatch`: (n, 268, 332 or 380)
    and (n, 13)."""
    observation = batch.observation
    privileged = layout.flatten({**observation, keys.GROUND_FRACTION: batch.ground_fraction},
                                layout.PRIVILEGED_OBSERVATION)
    return {"policy": layout.flatten(observation, layout.POLICY_OBSERVATION),
            "privileged": privileged}


def step_log(env: dm_env.Environment, timestep: dm_env.TimeStep) -> dict[str, float]:
    """Per-step values averaged per episode in the training log (rsl-rl "log" extras)."""
    task = env.task
    observation = timestep.observation
    reference = np.asarray(observation[keys.REFERENCE_CONTACTS])[0]
    measured = np.asarray(observation[keys.FOOT_CONTACTS])
    forward_velocity = float(observation[keys.BASE_LINEAR_VELOCITY][0])
    values = {f"Reward/{name}": float(value) for name, value in task.reward_terms.items()}
    values["Metrics/hamming_similarity"] = float(1.0 - np.mean(np.abs(reference - measured)) / 2)
    values["Metrics/velocity_error_mps"] = abs(forward_velocity - task.command.speed_mps)
    values["Metrics/sanitised_actions"] = float(task.num_sanitised_actions)
    values["Metrics/diverged"] = float(task.diverged)
    level = getattr(task, "episode_level", None)
    if level is not None:
        values["Curriculum/episode_level"] = float(level)
    return values


def step_log_batch(step: BatchStep) -> dict[str, np.ndarray]:
    """`step_log` of every sub-env of a `LocomotionBatch` step: {key: (n,)}."""
    observation = step.observation
    reference = observation[keys.REFERENCE_CONTACTS][:, 0]
    measured = observation[keys.FOOT_CONTACTS]
    forward_velocity = observation[keys.BASE_LINEAR_VELOCITY][:, 0]
    values = {f"Reward/{name}": value for name, value in step.reward_terms.items()}
    values["Metrics/hamming_similarity"] = 1.0 - np.mean(np.abs(reference - measured), axis=1) / 2
    values["Metrics/velocity_error_mps"] = np.abs(forward_velocity - step.speed_mps)
    values["Metrics/sanitised_actions"] = step.num_sanitised_actions.astype(float)
    values["Metrics/diverged"] = step.diverged.astype(float)
    if step.episode_level is not None:
        values["Curriculum/episode_level"] = step.episode_level
    return values


BATCH_FUNCTIONS = BatchFunctions(policy_and_privileged_batch, step_log_batch)
"""The two functions above, for `BatchedEnv(batch_fns=...)`."""
