"""Task registry and `load()`, in the style of `dm_control.suite`."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

from dm_control import composer

EnvFactory = Callable[..., composer.Environment]
_FACTORIES: dict[tuple[str, str], EnvFactory] = {}
_TAGS: dict[tuple[str, str], frozenset[str]] = {}


def register(robot: str, task: str, *tags: str) -> Callable[[EnvFactory], EnvFactory]:
    """Decorator registering `factory(seed=None, **task_kwargs)` as (robot, task)."""

    def decorator(factory: EnvFactory) -> EnvFactory:
        key = (robot, task)
        if key in _FACTORIES:
            raise ValueError(f"task {key} is already registered")
        _FACTORIES[key] = factory
        _TAGS[key] = frozenset(tags)
        return factory

    return decorator


def all_tasks() -> tuple[tuple[str, str], ...]:
    return tuple(sorted(_FACTORIES))


def tasks_with_tag(tag: str) -> tuple[tuple[str, str], ...]:
    return tuple(key for key in sorted(_FACTORIES) if tag in _TAGS[key])


def check_task(robot: str, task: str) -> None:
    """Raises ValueError naming the valid choices unless (robot, task) is registered."""
    robots = sorted({r for r, _ in _FACTORIES})
    if robot not in robots:
        raise ValueError(f"unknown robot {robot!r}; valid robots: {robots}")
    if (robot, task) not in _FACTORIES:
        valid = sorted(t for r, t in _FACTORIES if r == robot)
        raise ValueError(f"unknown task {task!r} for robot {robot!r}; valid tasks: {valid}")


def load(robot: str, task: str, *, seed: int | None = None, **task_kwargs: Any
         ) -> composer.Environment:
    """Builds the environment of (robot, task); task_kwargs override its default config."""
    check_task(robot, task)
    return _FACTORIES[(robot, task)](seed=seed, **task_kwargs)


def override_config(config: Any, overrides: dict[str, Any]) -> Any:
    """`dataclasses.replace` that names the valid keywords when given an unknown one.

    A mapping given for a field that holds a dataclass overrides that dataclass's own fields
    (recursively), so JSON such as ``{"reward": {"overshoot_penalty": 0.5}}`` works. A mapping
    for an optional dataclass field that is None builds that dataclass from its defaults, so
    ``{"thrown_objects": {"trigger_time_s": [5.0]}}`` works too.
    """
    valid = {f.name for f in dataclasses.fields(config)}
    unknown = sorted(set(overrides) - valid)
    if unknown:
        raise TypeError(
            f"unknown keyword(s) {unknown} for {type(config).__name__}; valid: {sorted(valid)}"
        )
    resolved = {}
    for name, value in overrides.items():
        current = getattr(config, name)
        if isinstance(value, Mapping):
            if current is None:
                current = _optional_dataclass(type(config), name)
            if dataclasses.is_dataclass(current):
                value = override_config(current, dict(value))
        resolved[name] = value
    return dataclasses.replace(config, **resolved)


def _optional_dataclass(config_type: type, name: str) -> Any:
    """A default instance of the dataclass in field `name`'s `X | None` type, else None."""
    hint = typing.get_type_hints(config_type)[name]
    if typing.get_origin(hint) not in (typing.Union, types.UnionType):
        return None
    candidates = [t for t in typing.get_args(hint)
                  if isinstance(t, type) and dataclasses.is_dataclass(t)]
    return candidates[0]() if len(candidates) == 1 else None
