"""A composer Environment whose physics substeps run as one call into C.

composer steps each control step's substeps from Python with per-substep hooks and
observable updates (150-260 us per control step here). loco_suite tasks need none of
that: the action is applied once per control step, and the per-substep quantities the
paper uses (foot contact fractions, power) come back as per-substep sensor data from
`mujoco.rollout`. Observables therefore update once per control step, so a buffer of
size 3 is the paper's 3-step history.
"""

from __future__ import annotations

from dm_control import composer

from loco_suite.simulation.observation_updater import ControlStepUpdater


class LocoEnvironment(composer.Environment):
    """`composer.Environment` for tasks that implement `step_physics(physics)`.

    Defaults differ from composer's on purpose: the MJCF is compiled once (terrains are
    re-randomised through `physics.bind`), and a physics divergence ends the episode
    (discount 0) instead of raising, so a training run never stops on it.
    """

    def __init__(self, task, *, time_limit: float, random_state=None, **kwargs) -> None:
        kwargs.setdefault("recompile_mjcf_every_episode", False)
        kwargs.setdefault("raise_exception_on_physics_error", False)
        kwargs.setdefault("strip_singleton_obs_buffer_dim", True)
        super().__init__(task, time_limit=time_limit, random_state=random_state, **kwargs)
        # The constructor compiled the model; composer would compile it again at the first
        # reset (after `initialize_episode_mjcf`, which no loco_suite entity uses).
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
            pad_with_initial_value,
        )

    def _substep(self, action) -> None:
        self._hooks.before_substep(self._physics_proxy, action, self._random_state)
        self._task.step_physics(self._physics)
        self._hooks.after_substep(self._physics_proxy, self._random_state)
