"""The task registry: `register` (a decorator on each task's env factory) and
`override_config`; `loco_suite.suite` loads from it."""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Callable, Mapping
from typing import Any

from dm_control import composer

EnvFactory = Callable[..., composer.Environment]
FACTORIES: dict[tuple[str, str], EnvFactory] = {}
TAGS: dict[tuple[str, str], frozenset[str]] = {}


def register(robot: str, task: str, *tags: str) -> Callable[[EnvFactory], EnvFactory]:
    """Decorator registering `factory(seed=None, **task_kwargs)` as (robot, task)."""

    def decorator(factory: EnvFactory) -> EnvFactory:
        key = (robot, task)
        if key in FACTORIES:
            raise ValueError(f"task {key} is already registered")
        FACTORIES[key] = factory
        TAGS[key] = frozenset(tags)
        return factory

    return decorator


def override_config(config: Any, overrides: dict[str, Any]) -> Any:
    """`dataclasses.replace` that names the valid keywords when given an unknown one.
    A mapping for a dataclass field (even a None one) overrides its fields recursively (JSON)."""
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

