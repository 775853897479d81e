"""`LocomotionBatch`: N `Locomotion` environments stepped together by one `LocomotionStep`.

The sub-envs' tasks become the worlds of one `LocomotionStep` (the composer task's MDP), run as
numpy over N; resets go through each sub-env's own composer `reset()`.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks import observations as keys
from loco_suite.tasks.locomotion import Locomotion
from loco_suite.tasks.locomotion_step import BatchStep, LocomotionStep
from loco_suite.tasks.observation_buffers import OBSERVATION_KEYS, REAR_OBSERVATION_KEYS

__all__ = ["BatchStep", "LocomotionBatch", "batch_incompatibility"]


def batch_incompatibility(env: object) -> str | None:
    """Why `env` cannot join a `LocomotionBatch` (None if it can)."""
    task = getattr(env, "task", None)
    if not isinstance(env, LocoEnvironment) or not isinstance(task, Locomotion):
        return (f"LocomotionBatch steps LocoEnvironments of a Locomotion task, got "
                f"{type(env).__name__} of {type(task).__name__}")
    observed = tuple(env.observation_spec())
    if observed not in (OBSERVATION_KEYS, REAR_OBSERVATION_KEYS):
        return (f"LocomotionBatch computes the observables {OBSERVATION_KEYS} (and "
                f"{keys.REAR_HEIGHTMAP}); this env has {observed} (step it alone instead)")
    return None


def _check_same(envs: Sequence[LocoEnvironment]) -> None:
    """Every sub-env must run the same batched maths: same configs, same observables."""
    for env in envs:
        reason = batch_incompatibility(env)
        if reason is not None:
            raise TypeError(reason)
    first = envs[0].task.config
    for env in envs:
        config = env.task.config
        for name in ("reward", "actions", "cpg", "timing", "lookaheads", "perception",
                     "blind_heightmap_m", "effective_noise", "rear_heightmap",
                     "steering_time_constant_s", "randomization", "actuator"):
            if getattr(config, name) != getattr(first, name):
                raise ValueError(f"sub-envs differ in LocomotionConfig.{name}; a batch needs "
                                 f"them equal")
        # Each task launches its own cube on its own triggers; the batch only asks whether.
        if (config.thrown_objects is None) != (first.thrown_objects is None):
            raise ValueError("sub-envs differ in whether objects are thrown "
                             "(LocomotionConfig.thrown_objects); a batch needs them alike")


class LocomotionBatch:
    """Steps `envs` (built alike) in lock-step; a sub-env's own `step()` then raises."""

    def __init__(self, envs: Sequence[LocoEnvironment]) -> None:
        if not envs:
            raise ValueError("LocomotionBatch needs at least one env")
        self._envs = list(envs)
        _check_same(self._envs)
        tasks = self._tasks = [env.task for env in self._envs]
        self._step = LocomotionStep(tasks, [env.physics for env in self._envs])
        self._step.time_limit_s[:] = [env.time_limit_s for env in self._envs]
        self._datas = [env.physics.data.ptr for env in self._envs]
        self.num_envs = len(self._envs)
        for index, task in enumerate(tasks):
            task.use_step(self._step, index)
            self.reset(index)

    @property
    def envs(self) -> list[LocoEnvironment]:
        return list(self._envs)

    @property
    def observation(self) -> dict[str, np.ndarray]:
        """The current observation of every sub-env (the batch's buffers, not copies)."""
        return self._step.observations

    @property
    def ground_fraction(self) -> np.ndarray:
        """(n, 4) fraction of the last step's substeps each foot touched the ground."""
        return self._step.ground_fraction

    def reset(self, index: int) -> None:
        """A new episode for sub-env `index`, drawn by its composer environment."""
        env = self._envs[index]
        env.reset()
        if env.physics.data.ptr is not self._datas[index]:
            raise RuntimeError(f"sub-env {index} compiled a new physics at its reset; a batch "
                               f"keeps each sub-env's MjData (recompile_mjcf_every_episode "
                               f"must stay False)")

    def step(self, actions: np.ndarray, ended: np.ndarray | None = None) -> BatchStep:
        """Applies `actions` (n, 12) rad and advances every sub-env one control step.
        Finished sub-envs are not reset here; `ended` ones' results are discarded."""
        self._step.apply_actions(actions, ended)
        diverged = np.zeros(self.num_envs, bool)
        for i, task in enumerate(self._tasks):
            if not self._step.physics(i):  # as composer: end the episode, warn
                logging.warning(task.substep_runner.divergence())
                diverged[i] = True
        return self._step.after_physics(diverged, ended)
