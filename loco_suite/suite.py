"""The suite's tasks, in the style of `dm_control.suite`: `load` and the listings over every
registered task (the A1's, registered by importing `a1_tasks`)."""

from __future__ import annotations

from typing import Any

from dm_control import composer

from loco_suite import a1_tasks  # noqa: F401  (registers the A1's tasks)
from loco_suite.registry import FACTORIES, TAGS


def all_tasks() -> tuple[tuple[str, str], ...]:
    return tuple(sorted(FACTORIES))


def tasks_with_tag(tag: str) -> tuple[tuple[str, str], ...]:
    return tuple(key for key in sorted(FACTORIES) if tag in TAGS[key])


def check_task(robot: str, task: str) -> None:
    """Raises ValueError naming the valid choices unless (robot, task) is registered."""
    robots = sorted({r for r, _ in FACTORIES})
    if robot not in robots:
        raise ValueError(f"unknown robot {robot!r}; valid robots: {robots}")
    if (robot, task) not in FACTORIES:
        valid = sorted(t for r, t in FACTORIES if r == robot)
        raise ValueError(f"unknown task {task!r} for robot {robot!r}; valid tasks: {valid}")


def load(robot: str, task: str, *, seed: int | None = None, **task_kwargs: Any
         ) -> composer.Environment:
    """Builds the environment of (robot, task); task_kwargs override its default config."""
    check_task(robot, task)
    return FACTORIES[(robot, task)](seed=seed, **task_kwargs)
