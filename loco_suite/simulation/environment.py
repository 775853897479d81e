"""A composer Environment whose physics substeps run as one call into C.

No per-substep Python hooks: per-substep quantities come back as sensor history, and
observables update once per control step (a buffer of 3 is the paper's 3-step history).
"""

from __future__ import annotations

from dm_control import composer

from loco_suite.simulation.observation_updater import ControlStepUpdater


class LocoEnvironment(composer.Environment):
    """`composer.Environment` for tasks that implement `step_physics(physics)`.
    The MJCF is compiled once, and a physics divergence ends the episode (discount 0)."""

    def __init__(self, task, *, time_limit: float, random_state=None, **kwargs) -> None:
        kwargs.setdefault("recompile_mjcf_every_episode", False)
        kwargs.setdefault("raise_exception_on_physics_error", False)
        kwargs.setdefault("strip_singleton_obs_buffer_dim", True)
        super().__init__(task, time_limit=time_limit, random_state=random_state, **kwargs)
        # Already compiled; skip composer's recompile at the first reset.
        self._mjcf_never_compiled = self._recompile_mjcf_every_episode
        self.time_limit_s = time_limit
        """Episodes end once the physics time reaches this (s)."""

    def _recompile_physics_and_update_observables(self) -> None:
        super()._recompile_physics_and_update_observables()
        self._n_sub_steps = 1  # one "substep" = the task's whole control step in C

    def _make_observation_updater(self) -> ControlStepUpdater:
        pad_with_initial_value = (
            self._delayed_observation_padding == composer.ObservationPadding.INITIAL_VALUE
        )
        return ControlStepUpdater(
            self._task.observables, 1, self._strip_singleton_obs_buffer_dim,
            pad_with_initial_value, task=self._task,
        )

    def _substep(self, action) -> None:
        self._hooks.before_substep(self._physics_proxy, action, self._random_state)
        self._task.step_physics(self._physics)
        self._hooks.after_substep(self._physics_proxy, self._random_state)
