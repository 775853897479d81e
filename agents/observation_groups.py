"""Observation groups and per-step log values for training (picklable module functions).

"policy": the paper's 268-vector (proprioception, IMU and joint history, reference
contacts, target displacement, raw heightmap; the encoder lives in the model).
"privileged": what the critic may add (paper: none); the measured foot contacts, the
ground-contact fractions of the last step and the command, all known in simulation.
"""

from __future__ import annotations

from collections.abc import Mapping

import dm_env
import numpy as np

from loco_suite.tasks import observations as keys
from loco_suite.tasks.observations import paper_observation

POLICY_HEIGHTMAP_START = 76
"""Index of the raw heightmap's first entry in the "policy" vector."""


def policy_and_privileged(observation: Mapping[str, np.ndarray], env: dm_env.Environment
                          ) -> dict[str, np.ndarray]:
    """{"policy": (268,), "privileged": (13,)} for one sub-env."""
    task = env.task
    privileged = np.concatenate([
        np.asarray(observation[keys.FOOT_CONTACTS], float),
        np.asarray(task.ground_fraction, float),
        np.asarray(observation[keys.COMMAND], float),
    ])
    return {"policy": paper_observation(observation), "privileged": privileged}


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
