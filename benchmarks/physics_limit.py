"""What the cores can simulate of a training workload: raw `mj_step` on every core at once.

`record` steps one env of the workload (a policy's trot, or random actions) and keeps the
MuJoCo state right before each control step's physics, with its controls
(`benchmarks.throughput.StateBeforePhysics`). `limit` replays them with raw
`mj_step(model, data, n_substeps)` in one process per core, all started together, and sums
their control steps/s: the samples/s a trainer bound by the physics alone would reach
(`benchmarks.ppo` reports its own against it).
"""

from __future__ import annotations

import multiprocessing
import os
import tempfile
import time
from dataclasses import dataclass

import mujoco
import numpy as np

STATE = mujoco.mjtState.mjSTATE_INTEGRATION
START_DELAY_S = 2.0
"""Lead time for the replay processes to load, so that all start stepping at once."""


@dataclass(frozen=True)
class Recording:
    """A workload's control steps: the compiled model (MJB bytes), each step's state before
    its physics and its controls."""

    model_mjb: bytes
    states: np.ndarray
    controls: np.ndarray
    n_substeps: int


def record(task: str, steps: int, task_kwargs: dict | None = None, policy=None,
           curriculum_state: dict | None = None, seed: int = 0) -> Recording:
    """`steps` control steps of ('a1', `task`), driven by `policy(observation)` or uniform
    random actions, the task's curriculum at `curriculum_state` if given (a checkpoint's)."""
    import loco_suite
    from benchmarks.throughput import StateBeforePhysics

    env = loco_suite.load("a1", task, seed=seed, **(task_kwargs or {}))
    if curriculum_state is not None:
        env.task.set_curriculum_state(curriculum_state)
    env.reset()  # composer compiles at the first reset; the recorder wraps the final runner
    before = StateBeforePhysics(env)
    spec, rng = env.action_spec(), np.random.default_rng(seed)
    model, data = env.physics.model.ptr, env.physics.data.ptr
    states, controls = [], []
    timestep = env.reset()
    for _ in range(steps):
        action = (rng.uniform(spec.minimum, spec.maximum) if policy is None
                  else policy(timestep.observation))
        timestep = env.step(action)
        states.append(before.state.copy())
        controls.append(data.ctrl.copy())
        if timestep.last():
            timestep = env.reset()
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "model.mjb")
        mujoco.mj_saveModel(model, path, None)
        with open(path, "rb") as f:
            mjb = f.read()
    return Recording(mjb, np.array(states), np.array(controls), env.task.timing.n_substeps)


def _replay(recording: Recording, repeats: int, start_at: float) -> float:
    """Control steps/s of raw `mj_step` over the recording, `repeats` times (one process)."""
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "model.mjb")
        with open(path, "wb") as f:
            f.write(recording.model_mjb)
        model = mujoco.MjModel.from_binary_path(path)
    data = mujoco.MjData(model)
    time.sleep(max(0.0, start_at - time.time()))
    elapsed = 0.0
    for _ in range(repeats):
        for state, controls in zip(recording.states, recording.controls, strict=True):
            mujoco.mj_setState(model, data, state, STATE)
            data.ctrl[:] = controls
            t0 = time.perf_counter()
            mujoco.mj_step(model, data, recording.n_substeps)
            elapsed += time.perf_counter() - t0
    return repeats * len(recording.states) / elapsed


def limit(recording: Recording, processes: int | None = None, repeats: int = 3) -> float:
    """Control steps/s of the recording replayed by `processes` (default: one per core)
    processes at once, summed."""
    processes = processes or os.cpu_count() or 1
    start_at = time.time() + START_DELAY_S
    with multiprocessing.get_context("spawn").Pool(processes) as pool:
        rates = pool.starmap(_replay, [(recording, repeats, start_at)] * processes)
    return float(sum(rates))
