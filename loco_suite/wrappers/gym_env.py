"""`GymEnv`: any loco_suite (dm_env / composer) environment behind the Gymnasium API.

A LAST step's discount 0 is `terminated`; > 0 is the time limit (`truncated`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import dm_env
import gymnasium
import numpy as np
from dm_control import composer
from dm_env import specs
from gymnasium import spaces

from loco_suite.suite import load
from loco_suite.tasks.observation_layout import one_world
from loco_suite.wrappers.batched import flatten_observation

ObsType = dict[str, np.ndarray] | np.ndarray
TRACKING_CAMERA = "a1/tracking"
"""The A1's side camera that follows its trunk."""


class GymEnv(gymnasium.Env[ObsType, np.ndarray]):
    """Gymnasium view of a composer environment: float32 `Dict` (or flat `Box`) observations.
    `reset(seed=s)` gives the episode of `loco_suite.load(..., seed=s)`."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 40}

    def __init__(self, env: composer.Environment, *, flatten: bool = False,
                 render_mode: str | None = None, render_height: int = 240,
                 render_width: int = 320, camera_id: int | str = TRACKING_CAMERA) -> None:
        """`camera_id` is a MuJoCo camera index or name; -1 is the free camera."""
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of "
                             f"{self.metadata['render_modes']}, got {render_mode!r}")
        self._env = env
        self._flatten = flatten
        self.render_mode = render_mode
        self._render_size = (render_height, render_width)
        self._camera_id = camera_id
        self._needs_reset = True
        self._closed = False
        self.metadata = {**self.metadata, "render_fps": round(1.0 / env.control_timestep())}
        obs_spec: Mapping[str, specs.Array] = env.observation_spec()
        if flatten:
            size = sum(int(np.prod(spec.shape)) for spec in obs_spec.values())
            self.observation_space = spaces.Box(-np.inf, np.inf, (size,), np.float32)
        else:
            self.observation_space = spaces.Dict({key: spaces.Box(
                -np.inf, np.inf, spec.shape, np.float32) for key, spec in obs_spec.items()})
        spec = env.action_spec()  # its bounds as float32 (unbounded for a plain specs.Array)
        low, high = (np.broadcast_to(np.asarray(getattr(spec, name, fill), np.float32),
                                     spec.shape).copy()
                     for name, fill in (("minimum", -np.inf), ("maximum", np.inf)))
        self.action_space = spaces.Box(low=low, high=high, shape=spec.shape, dtype=np.float32)

    @property
    def dm_env(self) -> composer.Environment:
        """The wrapped environment (its `task` and `physics` are there)."""
        return self._env

    def _observation(self, observation: Mapping[str, Any]) -> ObsType:
        if self._flatten:
            return flatten_observation(one_world(observation))[0]
        return {key: np.asarray(value, np.float32).copy() for key, value in observation.items()}

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[ObsType, dict[str, Any]]:
        """Starts an episode; `seed` (0 <= seed < 2**32) re-seeds it, `options` is unused.
        info: "randomization", the episode's draws, for a task with
        `LocomotionConfig.randomization` on."""
        super().reset(seed=seed)
        if seed is not None:
            self._env.random_state.seed(seed)
        timestep = self._env.reset()
        self._needs_reset = False
        draws = getattr(self._env.task, "episode_randomization", None)
        return self._observation(timestep.observation), ({"randomization": draws} if draws
                                                         else {})

    def step(self, action: np.ndarray) -> tuple[ObsType, float, bool, bool, dict[str, Any]]:
        """One control step. info: "discount" (dm_env), and for locomotion tasks the episode's
        "sanitised_actions" count, "diverged" flag and each weighted "reward/<term>"."""
        if self._needs_reset:
            raise RuntimeError("call reset() before step() and after an episode ends")
        timestep: dm_env.TimeStep = self._env.step(np.asarray(action, np.float64))
        last = timestep.last()
        self._needs_reset = last
        discount = float(timestep.discount)
        info: dict[str, Any] = {"discount": discount}
        task = self._env.task
        if hasattr(task, "reward_terms"):
            info["sanitised_actions"] = task.num_sanitised_actions
            info["diverged"] = task.diverged
            info.update({f"reward/{k}": float(v) for k, v in task.reward_terms.items()})
        return (self._observation(timestep.observation), float(timestep.reward),
                last and discount == 0.0, last and discount > 0.0, info)

    def render(self) -> np.ndarray | None:
        """An (H, W, 3) uint8 frame when `render_mode="rgb_array"`, else None."""
        if self.render_mode is None:
            return None
        height, width = self._render_size
        return self._env.physics.render(height, width, camera_id=self._camera_id)

    def close(self) -> None:
        """Frees the physics; calling it again does nothing."""
        if not self._closed:
            self._closed = True
            self._env.close()


def make_gym_env(robot: str, task: str, *, flatten: bool = False,
                 render_mode: str | None = None, render_height: int = 240,
                 render_width: int = 320, camera_id: int | str = TRACKING_CAMERA,
                 seed: int | None = None, **task_kwargs: Any) -> GymEnv:
    """`GymEnv(loco_suite.load(robot, task, seed=seed, **task_kwargs), ...)`."""
    return GymEnv(load(robot, task, seed=seed, **task_kwargs), flatten=flatten,
                  render_mode=render_mode, render_height=render_height,
                  render_width=render_width, camera_id=camera_id)
