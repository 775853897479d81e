"""A `BatchedEnv` worker: its shared-memory block's layout and the loop that serves the parent.

Pipes carry only the commands "step", "reset", "call_task", "attach", "close" and replies.
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
import os
import signal
import sys
import time
import traceback
from multiprocessing import connection, shared_memory
from typing import Any

import numpy as np

from loco_suite.simulation.physics_stepping import disable_mujoco_timer
from loco_suite.wrappers.env_groups import (
    FINAL_PREFIX,
    PENDING,
    EnvFn,
    InfoFn,
    ObservationFn,
    make_group,
)

Layout = tuple[tuple[str, int, tuple[int, ...], str], ...]
"""Each shared array's (name, byte offset, shape, dtype)."""
_clock = time.monotonic
_yield_core = getattr(os, "sched_yield", lambda: None)
MAIN_GUARD_EXIT_CODE = 78
"""Exit status of a worker that re-ran an unguarded main module (78: sysexits' EX_CONFIG)."""


def exit_if_importing_main() -> None:
    """Ends this process with `MAIN_GUARD_EXIT_CODE` if it is a worker still importing the
    main module, so the parent can name a missing main guard (`os._exit`: forkserver
    turns every exception into status 1)."""
    if not getattr(mp.current_process(), "_inheriting", False):  # multiprocessing's own flag
        return
    print(f"loco_suite ({mp.current_process().name}): the main module creates a BatchedEnv at "
          f'its top level; put that code under `if __name__ == "__main__":`', file=sys.stderr,
          flush=True)
    os._exit(MAIN_GUARD_EXIT_CODE)


def block_layout(num_envs: int, num_actions: int, groups: tuple[tuple[str, int], ...],
                 final_observations: bool = False, next_step_autoreset: bool = False
                 ) -> tuple[Layout, int]:
    """The shared block's layout (arrays 64-byte aligned) and its size in bytes."""
    arrays = [("actions", (num_envs, num_actions), "float64"), ("truncate", (num_envs,), "bool"),
              ("rewards", (num_envs,), "float32"), ("dones", (num_envs,), "bool"),
              ("time_outs", (num_envs,), "bool")]
    if next_step_autoreset:
        arrays.append((PENDING, (num_envs,), "bool"))
    prefixes = ("obs/", FINAL_PREFIX) if final_observations else ("obs/",)
    arrays += [(f"{prefix}{group}", (num_envs, size), "float32")
               for prefix in prefixes for group, size in groups]
    fields, offset = [], 0
    for name, shape, dtype in arrays:
        fields.append((name, offset, shape, dtype))
        offset += -(-int(np.prod(shape)) * np.dtype(dtype).itemsize // 64) * 64
    return tuple(fields), max(offset, 1)


def block_views(buffer: Any, layout: Layout) -> dict[str, np.ndarray]:
    """Numpy arrays over `buffer`, by name."""
    return {name: np.ndarray(shape, dtype, buffer=buffer, offset=offset)
            for name, offset, shape, dtype in layout}


def await_command(conn: connection.Connection, spin_s: float) -> None:
    """Returns once `conn` has a message or `spin_s` passed, yielding the core between polls
    (the blocking `recv` that follows then finds the message without a wake-up)."""
    deadline = _clock() + spin_s
    while not conn.poll() and _clock() < deadline:
        _yield_core()


def worker_main(conn: connection.Connection, env_fn: EnvFn, start: int, stop: int, seed: int,
                observation_fn: ObservationFn, info_fn: InfoFn | None,
                locomotion_batch: bool) -> None:
    """Worker loop: build the share, report its spec, attach the shared block, serve commands."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and shuts us down
    disable_mujoco_timer()  # nobody reads a worker's data.timer
    block, views = None, {}
    spin_s = 0.0  # each step command brings the parent's worker_spin_s
    try:
        group = make_group(env_fn, start, stop, seed, observation_fn, info_fn, locomotion_batch)
        conn.send(("ok", group.spec))
        while True:
            await_command(conn, spin_s)
            command, argument = conn.recv()
            if command == "step":
                spin_s = argument
                conn.send(("ok", group.step(views)))
            elif command == "reset":
                group.reset(views, argument)
                conn.send(("ok", None))
            elif command == "call_task":
                conn.send(("ok", group.call_task(*argument)))
            elif command == "attach":
                name, layout = argument
                block = shared_memory.SharedMemory(name=name)
                views = block_views(block.buf, layout)
                group.write_initial(views)
                conn.send(("ok", None))
            else:  # "close"
                group.close()
                return
    except EOFError:  # the parent is gone
        return
    except BaseException:  # anything else, SystemExit included, goes back to the parent
        with contextlib.suppress(OSError):
            conn.send(("error", traceback.format_exc()))
    finally:
        views.clear()
        if block is not None:
            block.close()
