"""A lean observation updater for observables refreshed once per control step.

With default observables (interval 1, no delay or aggregator) composer's ~300 us schedule is
"append the newest value", so histories shift in small arrays; else composer's updater. When
every enabled observable is one of the task's own, unbuffered and uncorrupted, each
observation is a copy of the task's row of its step's buffers (`observation_row`).
"""

from __future__ import annotations

import numpy as np
from dm_control.composer.observation import updater


def _is_plain(enabled) -> bool:
    observable = enabled.observable
    return (enabled.update_interval == updater.DEFAULT_UPDATE_INTERVAL
            and enabled.delay == updater.DEFAULT_DELAY
            and observable.aggregator is None
            and isinstance(enabled.buffer_size, int))


class ControlStepUpdater(updater.Updater):
    """`observation.Updater` for one update per control step, with composer's semantics.
    `task`: its `task_observables` (name -> observable) and `observation_row()` (name ->
    their values now), or None."""

    def __init__(self, observables, physics_steps_per_control_step: int,
                 strip_singleton_buffer_dim: bool, pad_with_initial_value: bool,
                 task=None) -> None:
        super().__init__(observables, physics_steps_per_control_step,
                         strip_singleton_buffer_dim, pad_with_initial_value)
        self._task = task

    def reset(self, physics, random_state) -> None:
        super().reset(physics, random_state)
        enabled = list(self._enabled_list)
        self._fast = not self._is_nested and all(_is_plain(e) for e in enabled)
        rows = getattr(self._task, "observation_row", None)
        own = getattr(self._task, "task_observables", {}) if rows is not None else {}
        self._direct = self._fast and self._strip_singleton_buffer_dim and bool(own) and all(
            e.buffer_size == 1 and e.observable is own.get(name) and e.observable.corruptor is None
            for name, e in self._enabled_structure.items())
        self._names = list(self._enabled_structure.keys())
        if not self._fast or self._direct:
            return
        self._callables = [e.observation_callable for e in enabled]
        # Start from composer's own first read, so padding semantics are exactly its own.
        self._buffers = [np.array(e.buffer.read(self._step_counter)) for e in enabled]
        # composer keeps a leading buffer axis unless singleton buffers are stripped.
        self._stacked = [e.buffer_size > 1 or not self._strip_singleton_buffer_dim
                         for e in enabled]

    def prepare_for_next_control_step(self) -> None:
        if not self._fast:
            super().prepare_for_next_control_step()

    def update(self) -> None:
        if not self._fast:
            super().update()
            return
        self._step_counter += 1
        if self._direct:
            return
        for buffer, stacked, observe in zip(self._buffers, self._stacked, self._callables,
                                            strict=True):
            if stacked:
                buffer[:-1] = buffer[1:]
                buffer[-1] = observe()
            else:
                buffer[...] = observe()

    def get_observation(self):
        if not self._fast:
            return super().get_observation()
        out = type(self._enabled_structure)()
        if self._direct:
            row = self._task.observation_row()
            for name in self._names:
                out[name] = row[name].copy()
            return out
        for name, buffer in zip(self._names, self._buffers, strict=True):
            out[name] = buffer.copy()
        return out
