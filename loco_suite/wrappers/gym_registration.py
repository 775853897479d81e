"""Gymnasium ids for every task in `loco_suite.ALL_TASKS` (e.g. "loco_suite/A1-FlatStand-v0").

Keywords go to `gym_env.make_gym_env` (or `gym_vector.GymVectorEnv` for `make_vec`); the time
limit is the task's own, so no `TimeLimit` wrapper is added.
"""

from __future__ import annotations

from typing import Any

import gymnasium

from loco_suite import ALL_TASKS

NAMESPACE = "loco_suite"
_ENTRY_POINT = "loco_suite.wrappers.gym_env:make_gym_env"
_VECTOR_ENTRY_POINT = "loco_suite.wrappers.gym_vector:make_gym_vector_env"


def _camel_case(name: str) -> str:
    return "".join(part.capitalize() for part in name.split("_"))


def env_id(robot: str, task: str) -> str:
    """Gymnasium id of (robot, task): ("a1", "flat_stand") -> "loco_suite/A1-FlatStand-v0"."""
    return f"{NAMESPACE}/{_camel_case(robot)}-{_camel_case(task)}-v0"


def _register_all() -> tuple[str, ...]:
    ids = []
    for robot, task in ALL_TASKS:
        gym_id = env_id(robot, task)
        if gym_id not in gymnasium.registry:
            gymnasium.register(gym_id, entry_point=_ENTRY_POINT,
                               vector_entry_point=_VECTOR_ENTRY_POINT,
                               kwargs={"robot": robot, "task": task})
        ids.append(gym_id)
    return tuple(ids)


ENV_IDS = _register_all()
"""The registered ids, in `ALL_TASKS` order."""


def make(robot: str, task: str, **kwargs: Any) -> gymnasium.Env:
    """`gymnasium.make(env_id(robot, task), **kwargs)`."""
    return gymnasium.make(env_id(robot, task), **kwargs)


def make_vec(robot: str, task: str, num_envs: int, **kwargs: Any) -> gymnasium.vector.VectorEnv:
    """`gymnasium.make_vec(env_id(robot, task), num_envs, **kwargs)`: a `GymVectorEnv`
    unless `vectorization_mode` says otherwise."""
    return gymnasium.make_vec(env_id(robot, task), num_envs, **kwargs)
