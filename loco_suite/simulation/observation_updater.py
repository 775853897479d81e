"""A lean observation updater for observables refreshed once per control step.

With default observables (interval 1, no delay or aggregator) composer's ~300 us schedule is
"append the newest value", so histories shift in small arrays; else composer's updater.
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
    """`observation.Updater` for one update per control step, with composer's semantics."""

    def reset(self, physics, random_state) -> None:
        super().reset(physics, random_state)
        enabled = list(self._enabled_list)
        self._fast = not self._is_nested and all(_is_plain(e) for e in enabled)
        if not self._fast:
            return
        self._callables = [e.observation_callable for e in enabled]
        # Start from composer's own first read, so padding semantics are exactly its own.
        self._buffers = [np.array(e.buffer.read(self._step_counter)) for e in enabled]
        # composer keeps a leading buffer axis unless singleton buffers are stripped.
        self._stacked = [e.buffer_size > 1 or not self._strip_singleton_buffer_dim
                         for e in enabled]
        self._names = list(self._enabled_structure.keys())

    def prepare_for_next_control_step(self) -> None:
        if not self._fast:
            super().prepare_for_next_control_step()

    def update(self) -> None:
        if not self._fast:
            super().update()
            return
        self._step_counter += 1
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
        for name, buffer in zip(self._names, self._buffers, strict=True):
            out[name] = buffer.copy()
        return out
