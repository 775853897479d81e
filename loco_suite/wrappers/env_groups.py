"""A worker's share of a `BatchedEnv`: its sub-envs stepped on the shared arrays.

`EnvGroup` steps each env in turn; `LocomotionGroup` steps them as one `LocomotionBatch`,
which `make_group` picks when asked and every sub-env supports it. Both call the same
observation and log functions, written over n worlds (an env alone: n = 1).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import dm_env
import numpy as np

from loco_suite.tasks.locomotion import Locomotion
from loco_suite.tasks.observation_layout import one_world
from loco_suite.wrappers.locomotion_batch import BatchStep, LocomotionBatch, batch_incompatibility

EnvFn = Callable[[int, int], dm_env.Environment]
ObservationFn = Callable[[Mapping[str, np.ndarray], Sequence[dm_env.Environment]],
                         Mapping[str, np.ndarray]]
"""Picklable: (observation of n envs, each entry (n, ...); the n envs) -> {group: (n, size)}."""
InfoFn = Callable[[BatchStep | dm_env.TimeStep], Mapping[str, np.ndarray]]
"""Picklable: a step of n envs (an env alone's: `one_world_step`) -> log values {key: (n,)}."""
EpisodeMeans = dict[str, list[float]]
"""Per info key: the per-step means of the episodes that just ended."""
FINAL_PREFIX = "final/"
"""Prefix of the shared arrays of finished sub-envs' last observations (`final_observations`)."""
PENDING = "pending"
"""Shared (N,) bool of next-step autoreset: sub-envs to reset (not step) at the next step."""


def one_world_step(env: dm_env.Environment, timestep: dm_env.TimeStep
                   ) -> BatchStep | dm_env.TimeStep:
    """The step of one env as one of n = 1 worlds: a Locomotion task's own `BatchStep`, else
    `timestep` with a leading axis on its reward, discount and observation."""
    task = getattr(env, "task", None)
    if isinstance(task, Locomotion):
        return task.step.last_step
    return timestep._replace(reward=np.array([timestep.reward]),
                             discount=np.array([timestep.discount]),
                             observation=one_world(timestep.observation))


@dataclasses.dataclass(frozen=True)
class GroupSpec:
    """What a worker reports about its sub-envs (flattened action bounds, group sizes)."""

    groups: tuple[tuple[str, int], ...]
    action_low: tuple[float, ...]
    action_high: tuple[float, ...]
    max_episode_steps: int | None
    control_timestep_s: float | None


def _spec(env: dm_env.Environment, groups: Mapping[str, np.ndarray]) -> GroupSpec:
    spec = env.action_spec()
    low, high = (np.broadcast_to(getattr(spec, name, fill), spec.shape).ravel().astype(float)
                 for name, fill in (("minimum", -np.inf), ("maximum", np.inf)))
    timing = getattr(getattr(env, "task", None), "timing", None)
    sizes = tuple((group, int(np.size(vec[0]))) for group, vec in groups.items())
    return GroupSpec(groups=sizes, action_low=tuple(low), action_high=tuple(high),
                     max_episode_steps=getattr(timing, "episode_steps", None),
                     control_timestep_s=getattr(timing, "control_timestep_s", None))


class _Group:
    """What `EnvGroup` and `LocomotionGroup` share: sub-envs [start, stop), their functions,
    the observation groups' check and the calls on every sub-env."""

    def __init__(self, envs: list[dm_env.Environment], start: int,
                 observation_fn: ObservationFn, info_fn: InfoFn | None) -> None:
        self._envs, self._start, self._stop = envs, start, start + len(envs)
        self._observation_fn, self._info_fn = observation_fn, info_fn
        self._group_names: set[str] | None = None
        self._keep_final, self._pending = False, None  # set by `write_initial`

    def _groups(self, observation: Mapping[str, np.ndarray],
                envs: Sequence[dm_env.Environment]) -> Mapping[str, np.ndarray]:
        """`observation_fn`'s groups, checked to be the first call's."""
        groups = self._observation_fn(observation, envs)
        if self._group_names is None:
            self._group_names = set(groups)
        elif groups.keys() != self._group_names:
            raise ValueError(f"observation_fn returned groups {sorted(groups)}, expected "
                             f"{sorted(self._group_names)}")
        return groups

    def call_task(self, method: str, args: tuple) -> list[Any]:
        """`env.task.<method>(*args)` for every env (an attribute's value if not callable;
        None where the task has no such attribute)."""
        results = []
        for env in self._envs:
            value = getattr(getattr(env, "task", None), method, None)
            results.append(value(*args) if callable(value) else value)
        return results

    def write_initial(self, views: dict[str, np.ndarray]) -> None:
        """Attaches to the shared block, reading once what it asks of resets (keep the final
        observations; the next-step autoreset flags or None), and writes the first ones."""
        self._keep_final = any(name.startswith(FINAL_PREFIX) for name in views)
        self._pending = views.get(PENDING)
        self._write_first(views)

    def reset(self, views: dict[str, np.ndarray], seed: int | None) -> None:
        """New episodes for every sub-env (sub-env i re-seeded with `seed + i` unless None:
        its episodes then are `load(seed=seed + i)`'s)."""
        for local, env in enumerate(self._envs):
            if seed is not None:
                env.random_state.seed(seed + self._start + local)
            self._restart(local, views)
        if self._pending is not None:
            self._pending[self._start:self._stop] = False

    def close(self) -> None:
        for env in self._envs:
            env.close()


class EnvGroup(_Group):
    """Sub-envs [start, stop), each stepped alone through its dm_env interface."""

    def __init__(self, envs: list[dm_env.Environment], start: int,
                 observation_fn: ObservationFn, info_fn: InfoFn | None) -> None:
        super().__init__(envs, start, observation_fn, info_fn)
        self._episode_infos: list[dict[str, list[float]]] = [{} for _ in self._envs]
        self._initial = [self._observe(env, env.reset()) for env in self._envs]
        self.spec = _spec(envs[0], self._initial[0])
        self._action_shape = tuple(self._envs[0].action_spec().shape)

    def _observe(self, env: dm_env.Environment, timestep: dm_env.TimeStep
                 ) -> Mapping[str, np.ndarray]:
        return self._groups(one_world(timestep.observation), [env])

    def _write(self, views: dict[str, np.ndarray], index: int,
               groups: Mapping[str, np.ndarray], prefix: str = "obs/") -> None:
        for group, vec in groups.items():
            views[f"{prefix}{group}"][index] = np.ravel(vec)

    def _write_first(self, views: dict[str, np.ndarray]) -> None:
        for local, groups in enumerate(self._initial):
            self._write(views, self._start + local, groups)
        self._initial = []

    def step(self, views: dict[str, np.ndarray]) -> EpisodeMeans:
        """Steps every sub-env with its action row; resets the finished ones."""
        actions, truncate = views["actions"], views["truncate"]
        pending = self._pending
        finished: EpisodeMeans = {}
        for local, env in enumerate(self._envs):
            index = self._start + local
            if pending is not None and pending[index]:  # next-step autoreset: reset only
                pending[index] = False
                views["rewards"][index] = 0.0
                views["dones"][index] = views["time_outs"][index] = False
                self._write(views, index, self._observe(env, env.reset()))
                continue
            timestep = env.step(actions[index].reshape(self._action_shape))
            infos = self._episode_infos[local]
            if self._info_fn is not None:
                for key, values in self._info_fn(one_world_step(env, timestep)).items():
                    infos.setdefault(key, []).append(float(values[0]))
            last = timestep.last()
            done = last or bool(truncate[index])
            views["rewards"][index] = timestep.reward
            views["dones"][index] = done
            views["time_outs"][index] = timestep.discount > 0.0 if last else done
            if done:
                for key, values in infos.items():
                    finished.setdefault(key, []).append(float(np.mean(values)))
                self._episode_infos[local] = {}
                if self._keep_final:
                    self._write(views, index, self._observe(env, timestep), FINAL_PREFIX)
                if pending is not None:
                    pending[index] = True
                else:
                    timestep = env.reset()
            self._write(views, index, self._observe(env, timestep))
        return finished

    def _restart(self, local: int, views: dict[str, np.ndarray]) -> None:
        """A new episode for sub-env `local`, its log cleared and its observation written."""
        self._episode_infos[local] = {}
        env = self._envs[local]
        self._write(views, self._start + local, self._observe(env, env.reset()))


class LocomotionGroup(_Group):
    """Sub-envs [start, stop) of a `Locomotion` task, stepped together as a `LocomotionBatch`."""

    def __init__(self, envs: list[dm_env.Environment], start: int,
                 observation_fn: ObservationFn, info_fn: InfoFn | None) -> None:
        super().__init__(envs, start, observation_fn, info_fn)
        self._batch = LocomotionBatch(envs)
        self.spec = _spec(envs[0], self._groups(self._batch.observation, envs))
        self._sums: dict[str, np.ndarray] = {}
        self._steps = np.zeros(len(envs), np.int64)

    def _write(self, views: dict[str, np.ndarray], rows: np.ndarray | slice = slice(None),
               prefix: str = "obs/") -> None:
        """The batch's observation groups into `views` (only the share's `rows`, local)."""
        groups = self._groups(self._batch.observation, self._envs)
        for group, values in groups.items():
            views[f"{prefix}{group}"][self._start:self._stop][rows] = values[rows]

    _write_first = _write  # the batch's observation now: every sub-env's first

    def step(self, views: dict[str, np.ndarray]) -> EpisodeMeans:
        """Steps the batch; resets the finished sub-envs, then writes every observation."""
        rows = slice(self._start, self._stop)
        pending = None if self._pending is None else self._pending[rows]
        held = None if pending is None else pending.copy()  # reset after stepping, results dropped
        result = self._batch.step(views["actions"][rows], ended=held)
        self._steps += 1
        if self._info_fn is not None:
            for key, values in self._info_fn(result).items():
                self._sums.setdefault(key, np.zeros(self._batch.num_envs))
                self._sums[key] += values
        done = result.last | views["truncate"][rows]
        time_outs = np.where(result.last, result.discount > 0.0, done)
        reward = result.reward
        if held is not None:
            done &= ~held
            time_outs &= ~held
            reward = np.where(held, 0.0, reward)
        views["rewards"][rows] = reward
        views["dones"][rows] = done
        views["time_outs"][rows] = time_outs
        finished: EpisodeMeans = {key: [] for key in self._sums}
        if self._keep_final and done.any():
            self._write(views, done, FINAL_PREFIX)
        for local in np.flatnonzero(done):
            for key, sums in self._sums.items():
                finished[key].append(float(sums[local] / self._steps[local]))
            if pending is None:
                self._restart(int(local))
        if pending is not None:
            for local in np.flatnonzero(held):
                self._restart(int(local))
            pending[:] = done
        self._write(views)
        return {key: means for key, means in finished.items() if means}

    def _restart(self, local: int, views: dict[str, np.ndarray] | None = None) -> None:
        """A new episode for sub-env `local`, its log sums cleared (its observation written
        with the others' by `_write`)."""
        for sums in self._sums.values():
            sums[local] = 0.0
        self._steps[local] = 0
        self._batch.reset(local)

    def reset(self, views: dict[str, np.ndarray], seed: int | None) -> None:
        super().reset(views, seed)
        self._write(views)


def make_group(env_fn: EnvFn, start: int, stop: int, seed: int, observation_fn: ObservationFn,
               info_fn: InfoFn | None, locomotion_batch: bool) -> EnvGroup | LocomotionGroup:
    """Builds sub-envs [start, stop) (sub-env i is `env_fn(i, seed + i)`) and their group:
    one `LocomotionBatch` when `locomotion_batch` and every sub-env supports it, else one by
    one."""
    envs = [env_fn(index, seed + index) for index in range(start, stop)]
    group = LocomotionGroup if locomotion_batch and all(
        batch_incompatibility(env) is None for env in envs) else EnvGroup
    return group(envs, start, observation_fn, info_fn)
