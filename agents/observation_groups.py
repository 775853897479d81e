"""Observation groups and per-step log values for training (picklable module functions).

"policy": the paper's 268-vector with the raw heightmap (then any rear heightmap's readings);
"privileged": what the critic adds (paper: none): foot contacts, ground fractions, command.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import dm_env
import numpy as np

from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks import observations as keys
from loco_suite.wrappers.locomotion_batch import BatchStep

POLICY_HEIGHTMAP_START = layout.proprioceptive_size()
"""Index of the raw heightmap's first entry in the "policy" vector (76): the encoder's split."""


def policy_and_privileged(observation: Mapping[str, np.ndarray],
                          envs: Sequence[dm_env.Environment]) -> dict[str, np.ndarray]:
    """{"policy": (n, 268), or (n, 332) / (n, 380) with a rear heightmap, "privileged":
    (n, 13)} of n sub-envs (an env alone: n = 1)."""
    ground_fraction = np.stack([env.task.ground_fraction for env in envs])
    privileged = layout.flatten({**observation, keys.GROUND_FRACTION: ground_fraction},
                                layout.PRIVILEGED_OBSERVATION)
    return {"policy": layout.flatten(observation, layout.POLICY_OBSERVATION),
            "privileged": privileged}


def step_log(step: BatchStep) -> dict[str, np.ndarray]:
    """Per-step values {key: (n,)} of a step's n sub-envs, averaged per episode in the
    training log (rsl-rl "log" extras)."""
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
