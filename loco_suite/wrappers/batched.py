"""`BatchedEnv`: N dm_env environments stepped in lock-step by W worker processes (numpy only).

Arrays live in one shared-memory block; pipes carry commands. Sub-env i is `env_fn(i, seed + i)`,
so results depend on the seed, not on W. "forkserver" with loco_suite preloaded: no inherited
torch threads or EGL context, yet no per-worker import cost.
"""

from __future__ import annotations

import contextlib
import dataclasses
import multiprocessing as mp
import os
import secrets
import sys
import time
import weakref
from collections.abc import Mapping, Sequence
from multiprocessing import connection, resource_tracker, shared_memory
from typing import Any

import dm_env
import numpy as np

from loco_suite.suite import load
from loco_suite.wrappers.batch_worker import (
    MAIN_GUARD_EXIT_CODE,
    block_layout,
    block_views,
    exit_if_importing_main,
    worker_main,
)
from loco_suite.wrappers.env_groups import (
    FINAL_PREFIX,
    EnvFn,
    EnvGroup,
    GroupSpec,
    InfoFn,
    LocomotionGroup,
    ObservationFn,
    make_group,
)

START_METHOD = "forkserver"
AUTORESET_MODES = ("same_step", "next_step")
WAIT_SLICE_S = 1.0
"""Wait slice (s); a longer slice (process suspended) counts as asked, so it is not a hang."""
_clock = time.monotonic
WORKER_SPIN_S = 0.02
"""A worker polls for the next command this long (s) before blocking (a wake costs 0.3-1 ms)."""


class WorkerError(RuntimeError):
    """A worker raised, died or hung; `traceback` is the worker's traceback text, if it sent one."""

    def __init__(self, worker: int, message: str, traceback_text: str = "") -> None:
        detail = f"\n--- worker {worker} traceback ---\n{traceback_text}" if traceback_text else ""
        super().__init__(f"worker {worker} {message}{detail}")
        self.worker = worker
        self.traceback = traceback_text


@dataclasses.dataclass(frozen=True)
class TaskFactory:
    """Picklable `env_fn`: `loco_suite.load(robot, task, seed=seed, **kwargs)`."""

    robot: str
    task: str
    kwargs: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def __call__(self, index: int, seed: int) -> dm_env.Environment:
        return load(self.robot, self.task, seed=seed, **self.kwargs)


def flatten_observation(observation: Mapping[str, Any]) -> np.ndarray:
    """(n, size) float32: every entry of n worlds' observation (leading axis n), flattened
    and concatenated in sorted key order (one env's: `flatten_observation(one_world(o))[0]`)."""
    return np.concatenate([np.asarray(observation[key], np.float32).reshape(
        len(observation[key]), -1) for key in sorted(observation)], axis=1)


def default_observation_fn(observation: Mapping[str, Any], envs: Sequence[dm_env.Environment]
                           ) -> dict[str, np.ndarray]:
    """One group, "policy": `flatten_observation` of the whole observation."""
    return {"policy": flatten_observation(observation)}


@dataclasses.dataclass
class _Resources:
    """What `close()` releases; kept apart from BatchedEnv so a finalizer can hold it."""

    processes: list[mp.process.BaseProcess] = dataclasses.field(default_factory=list)
    conns: list[connection.Connection] = dataclasses.field(default_factory=list)
    block: shared_memory.SharedMemory | None = None
    views: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    group: EnvGroup | LocomotionGroup | None = None

    def release(self) -> None:
        """Stops the workers (asking first, killing after 2 s) and frees the shared block."""
        for conn in self.conns:
            with contextlib.suppress(OSError):
                conn.send(("close", None))
        deadline = time.monotonic() + 2.0
        for process in self.processes:
            process.join(max(deadline - time.monotonic(), 0.0))
            if process.is_alive():  # hung: it holds nothing that the kernel does not reclaim
                process.kill()
                process.join()
        for conn in self.conns:
            conn.close()
        self.views.clear()
        if self.block is not None:
            self.block.unlink()
            with contextlib.suppress(BufferError):  # a view still referenced (a traceback frame)
                self.block.close()
        if self.group is not None:
            self.group.close()


def _context(start_method: str) -> mp.context.BaseContext:
    context = mp.get_context(start_method)
    resource_tracker.ensure_running()  # before any fork, so that workers share this one
    if start_method == "forkserver":
        context.set_forkserver_preload(["__main__", "loco_suite"])  # no-op once it runs
    return context


class BatchedEnv:
    """`num_envs` sub-envs stepped together by `num_workers` processes (0: in this process).

    `locomotion_batch` steps a worker's Locomotion sub-envs as one `LocomotionBatch`; `autoreset`
    is "same_step" or Gymnasium's "next_step". A failing worker raises `WorkerError` after cleanup.
    """

    def __init__(self, env_fn: EnvFn, num_envs: int, *, seed: int = 0,
                 num_workers: int | None = None, observation_fn: ObservationFn | None = None,
                 info_fn: InfoFn | None = None, locomotion_batch: bool = False,
                 start_method: str = START_METHOD, step_timeout_s: float = 30.0,
                 start_timeout_s: float = 300.0, worker_spin_s: float = WORKER_SPIN_S,
                 final_observations: bool = False, autoreset: str = "same_step") -> None:
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        if autoreset not in AUTORESET_MODES:
            raise ValueError(f"autoreset must be one of {AUTORESET_MODES}, got {autoreset!r}")
        if final_observations and autoreset == "next_step":
            raise ValueError('final_observations is for autoreset="same_step" (next-step '
                             'autoreset returns the last observation itself)')
        workers = (os.cpu_count() or 1) if num_workers is None else num_workers
        if workers < 0:
            raise ValueError(f"num_workers must be >= 0, got {num_workers}")
        self.num_envs = num_envs
        self.num_workers = min(workers, num_envs)
        self.worker_spin_s = worker_spin_s
        self._step_timeout_s = step_timeout_s
        self._start_timeout_s = start_timeout_s
        self._start_method = start_method
        self._res = _Resources()
        self._finalizer = weakref.finalize(self, self._res.release)
        observation_fn = observation_fn or default_observation_fn
        if self.num_workers == 0:
            self._res.group = make_group(env_fn, 0, num_envs, seed, observation_fn, info_fn,
                                         locomotion_batch)
            specs = [self._res.group.spec]
        else:
            exit_if_importing_main()  # in a worker re-running an unguarded main module
            context = _context(start_method)
            bounds = [w * num_envs // self.num_workers for w in range(self.num_workers + 1)]
            try:  # e.g. an env_fn that does not pickle
                for w in range(self.num_workers):
                    parent_end, child_end = context.Pipe()
                    args = (child_end, env_fn, bounds[w], bounds[w + 1], seed, observation_fn,
                            info_fn, locomotion_batch)
                    process = context.Process(target=worker_main, args=args, daemon=True,
                                              name=f"BatchedEnv-worker-{w}")
                    process.start()
                    child_end.close()
                    self._res.processes.append(process)
                    self._res.conns.append(parent_end)
            except BaseException:
                self.close()
                raise
            specs = self._gather(start_timeout_s)
        spec: GroupSpec = specs[0]
        self.observation_sizes: dict[str, int] = dict(spec.groups)
        """Size of each observation group's vector."""
        self.action_low = np.array(spec.action_low)
        self.action_high = np.array(spec.action_high)
        self.num_actions = self.action_low.size
        self.max_episode_steps = spec.max_episode_steps
        """`env.task.timing.episode_steps` of the sub-envs (None if they have none)."""
        self.control_timestep_s = spec.control_timestep_s
        """`env.task.timing.control_timestep_s` (s) of the sub-envs (None if they have none)."""
        self.final_observations = final_observations
        self.autoreset = autoreset
        layout, size = block_layout(num_envs, self.num_actions, spec.groups, final_observations,
                                    next_step_autoreset=autoreset == "next_step")
        if self.num_workers == 0:
            self._res.views.update(block_views(bytearray(size), layout))
            self._res.group.write_initial(self._res.views)
        else:
            name = f"loco_{os.getpid()}_{secrets.token_hex(6)}"
            self._res.block = shared_memory.SharedMemory(name=name, create=True, size=size)
            self._res.views.update(block_views(self._res.block.buf, layout))
            self._broadcast(("attach", (name, layout)))
            self._gather(start_timeout_s)

    @property
    def worker_spin_s(self) -> float:
        """How long (s) each worker polls before it blocks (`WORKER_SPIN_S`); settable."""
        return self._worker_spin_s

    @worker_spin_s.setter
    def worker_spin_s(self, value: float) -> None:
        if not isinstance(value, int | float | np.floating | np.integer) or not 0.0 <= value <= 1.0:
            raise ValueError(f"worker_spin_s must be a number of seconds in [0, 1], got {value!r}")
        self._worker_spin_s = float(value)

    @property
    def observations(self) -> dict[str, np.ndarray]:
        """Current observation of every sub-env, per group (copies)."""
        self._check_open()
        return {group: self._res.views[f"obs/{group}"].copy() for group in self.observation_sizes}

    def step(self, actions: np.ndarray, truncate: np.ndarray | None = None
             ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps all sub-envs, auto-resetting finished ones; `truncate` (N,) forces time-outs.

        Returns (observations, rewards, dones, infos) with infos "time_outs", "log" and, with
        `final_observations`, "final_observations" (valid in rows where `dones`).
        """
        self._check_open()
        views = self._res.views
        views["actions"][:] = np.asarray(actions, np.float64).reshape(self.num_envs, -1)
        views["truncate"][:] = False if truncate is None else truncate
        if self._res.group is not None:
            replies = [self._res.group.step(views)]
        else:
            self._broadcast(("step", self._worker_spin_s))
            replies = self._gather(self._step_timeout_s)
        keys = dict.fromkeys(key for reply in replies for key in reply)
        log = {key: float(np.mean([m for reply in replies for m in reply.get(key, [])]))
               for key in keys}
        infos = {"time_outs": views["time_outs"].copy(), "log": log}
        dones = views["dones"].copy()
        if self.final_observations and dones.any():
            infos["final_observations"] = {
                group: views[f"{FINAL_PREFIX}{group}"].copy() for group in self.observation_sizes}
        return self.observations, views["rewards"].copy(), dones, infos

    def reset(self, seed: int | None = None) -> dict[str, np.ndarray]:
        """Starts a new episode in every sub-env; `seed` re-seeds sub-env i with `seed + i`."""
        self._check_open()
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)
                                 or not 0 <= seed <= 2**32 - self.num_envs):
            raise ValueError(f"seed must be None or an integer in [0, 2**32 - num_envs], "
                             f"got {seed!r}")
        seed = None if seed is None else int(seed)
        if self._res.group is not None:
            self._res.group.reset(self._res.views, seed)
        else:
            self._broadcast(("reset", seed))
            self._gather(self._start_timeout_s)  # resets, like the build, scale with the share
        return self.observations

    def call_task(self, method: str, *args: Any) -> list[Any]:
        """Calls `env.task.<method>(*args)` in every sub-env (None where missing), in order.
        Arguments and results travel by pipe: keep them small."""
        self._check_open()
        if self._res.group is not None:
            return self._res.group.call_task(method, args)
        self._broadcast(("call_task", (method, args)))
        return [result for reply in self._gather(self._step_timeout_s) for result in reply]

    def close(self) -> None:
        """Stops the workers and frees the shared memory; calling it again does nothing."""
        self._finalizer()

    def __enter__(self) -> BatchedEnv:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _check_open(self) -> None:
        if not self._finalizer.alive:
            raise RuntimeError("BatchedEnv is closed")

    def _broadcast(self, message: tuple[str, Any]) -> None:
        for conn in self._res.conns:
            with contextlib.suppress(OSError):  # a dead worker: `_gather` reports it
                conn.send(message)

    def _death(self, worker: int) -> str:
        """Why `worker` died: its exit code, or the missing main guard that killed it."""
        process = self._res.processes[worker]
        process.join(1.0)
        if process.exitcode != MAIN_GUARD_EXIT_CODE:
            return f"died (exit code {process.exitcode})"
        script = getattr(sys.modules["__main__"], "__file__", "your main module")
        return (f'died while starting: the script that created the BatchedEnv ({script}) has '
                f'no `if __name__ == "__main__":` guard. Worker processes start by importing '
                f"your main module (multiprocessing's {self._start_method!r} start method), so "
                f"the module's top level must not create environments; put that code under "
                f'`if __name__ == "__main__":`.')

    def _fail(self, worker: int, message: str, traceback_text: str = "") -> None:
        self.close()
        raise WorkerError(worker, message, traceback_text)

    def _gather(self, timeout_s: float) -> list[Any]:
        """One reply per worker; raises `WorkerError` on an error, a death or a timeout."""
        conns, processes = self._res.conns, self._res.processes
        replies: list[Any] = [None] * len(conns)
        pending = set(range(len(conns)))
        waited_s = 0.0
        while pending:
            waitables = [conns[w] for w in pending] + [processes[w].sentinel for w in pending]
            asked_s = min(WAIT_SLICE_S, timeout_s - waited_s)
            start = _clock()
            ready = connection.wait(waitables, timeout=asked_s)
            waited_s += min(_clock() - start, asked_s)
            if not ready:
                if waited_s >= timeout_s:
                    self._fail(min(pending), f"did not answer within {timeout_s:g} s (hung?)")
                continue
            for w in sorted(pending):
                if conns[w] in ready or processes[w].sentinel in ready:
                    replies[w] = self._receive(w)
                    pending.discard(w)
        return replies

    def _receive(self, worker: int) -> Any:
        conn = self._res.conns[worker]
        try:
            status, payload = conn.recv() if conn.poll() else ("died", None)
        except (EOFError, OSError):
            status, payload = "died", None
        if status == "died":
            self._fail(worker, self._death(worker))
        if status == "error":
            self._fail(worker, "raised", payload)
        return payload
