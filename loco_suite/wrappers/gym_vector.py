"""`GymVectorEnv`: N sub-envs of one task behind Gymnasium's `VectorEnv`, stepped by `BatchedEnv`.

Autoreset is Gymnasium's next-step by default; SAME_STEP returns the last observation in
info["final_obs"]. Observations: "flat" (`GymEnv(flatten=True)`'s) or "policy" (the paper's 268).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import dm_env
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from loco_suite.suite import check_task
from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks import observations as keys
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory, flatten_observation

GROUP = "obs"
"""The one observation group the vector env's `BatchedEnv` carries."""


def flat_observation(observation: Mapping[str, Any], envs: Sequence[dm_env.Environment]
                     ) -> dict[str, np.ndarray]:
    """{GROUP: `flatten_observation`}: `GymEnv(flatten=True)`'s vector of each sub-env."""
    return {GROUP: flatten_observation(observation)}


def policy_observation_vector(observation: Mapping[str, Any],
                              envs: Sequence[dm_env.Environment]) -> dict[str, np.ndarray]:
    """{GROUP: `policy_observation`} of each sub-env (268 floats, or 332 / 380), float32."""
    missing = [key for key in keys.PAPER_OBSERVATION_KEYS if key not in observation]
    if missing:
        raise ValueError(f'observation="policy" needs a locomotion task\'s observables; this '
                         f'task lacks {missing} (use observation="flat")')
    return {GROUP: layout.flatten(observation, layout.POLICY_OBSERVATION).astype(np.float32)}


_AUTORESET = {AutoresetMode.NEXT_STEP: "next_step", AutoresetMode.SAME_STEP: "same_step"}
"""Gymnasium's autoreset modes -> `BatchedEnv`'s."""
OBSERVATION_LAYOUTS = {"flat": flat_observation, "policy": policy_observation_vector}
"""Layout name -> observation function."""


class GymVectorEnv(VectorEnv):
    """`num_envs` sub-envs of `loco_suite.load(robot, task, **task_kwargs)` as a Gymnasium
    vector env; sub-env i has seed `seed + i` (None: drawn from the OS)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, robot: str, task: str, num_envs: int, *, observation: str = "flat",
                 num_workers: int | None = None, seed: int | None = None,
                 autoreset_mode: str | AutoresetMode = AutoresetMode.NEXT_STEP,
                 **task_kwargs: Any) -> None:
        check_task(robot, task)  # here, not in a worker's traceback
        if observation not in OBSERVATION_LAYOUTS:
            raise ValueError(f"observation must be one of {sorted(OBSERVATION_LAYOUTS)}, "
                             f"got {observation!r}")
        modes = {mode.value: mode for mode in _AUTORESET}
        mode = modes.get(autoreset_mode.value if isinstance(autoreset_mode, AutoresetMode)
                         else autoreset_mode)
        if mode is None:
            raise ValueError(f"autoreset_mode must be one of {sorted(modes)} (or their "
                             f"AutoresetMode), got {autoreset_mode!r}")
        self._same_step = mode == AutoresetMode.SAME_STEP
        if isinstance(num_envs, bool) or not isinstance(num_envs, int | np.integer):
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if seed is None:
            seed = int(np.random.SeedSequence().generate_state(1)[0] >> 1)
        self._batched = BatchedEnv(
            TaskFactory(robot, task, task_kwargs), int(num_envs), seed=seed,
            num_workers=num_workers, observation_fn=OBSERVATION_LAYOUTS[observation],
            locomotion_batch=True, final_observations=self._same_step,
            autoreset=_AUTORESET[mode])
        self.num_envs = self._batched.num_envs
        size = self._batched.observation_sizes[GROUP]
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        self.single_action_space = spaces.Box(
            self._batched.action_low.astype(np.float32),
            self._batched.action_high.astype(np.float32), dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.render_mode = None
        self.metadata = {**self.metadata, "autoreset_mode": mode, "render_fps": round(
            1.0 / (self._batched.control_timestep_s or 1.0))}

    @property
    def batched(self) -> BatchedEnv:
        """The `BatchedEnv` underneath (e.g. its `call_task` for curriculum state)."""
        return self._batched

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[np.ndarray, dict[str, Any]]:
        """New episodes in every sub-env; with `seed`, sub-env i is re-seeded `seed + i`."""
        if options:
            raise ValueError(f"reset takes no options, got {options!r}")
        observations = self._batched.reset(seed)  # checks the seed first
        super().reset(seed=None if seed is None else int(seed))
        return observations[GROUP], {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                 np.ndarray, dict[str, Any]]:
        """One control step of every sub-env; `actions` (num_envs, 12) rad."""
        actions = np.asarray(actions, np.float64)
        if actions.shape != self.action_space.shape:
            raise ValueError(f"actions must have shape {self.action_space.shape}, "
                             f"got {actions.shape}")
        observations, rewards, dones, infos = self._batched.step(actions)
        time_outs = infos["time_outs"]
        info: dict[str, Any] = {}
        if self._same_step and dones.any():
            final = np.full(self.num_envs, None, dtype=object)
            for index in np.flatnonzero(dones):
                final[index] = infos["final_observations"][GROUP][index]
            info["final_obs"], info["_final_obs"] = final, dones.copy()
        return (observations[GROUP], rewards.astype(np.float64), dones & ~time_outs,
                dones & time_outs, info)

    def close_extras(self, **kwargs: Any) -> None:
        self._batched.close()


def make_gym_vector_env(robot: str, task: str, num_envs: int = 1, *, flatten: bool = True,
                        render_mode: str | None = None, **kwargs: Any) -> GymVectorEnv:
    """`gymnasium.make_vec`'s entry point: flat observations, no rendering (else use "sync")."""
    if not flatten or render_mode is not None:
        raise ValueError('the loco_suite vector env has flat observations and no render mode; '
                         'pass vectorization_mode="sync" or "async" for flatten=False or '
                         'render_mode')
    return GymVectorEnv(robot, task, num_envs, **kwargs)
