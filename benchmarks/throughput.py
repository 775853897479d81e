"""Environment control steps/s per task against raw `mj_step` of the identical model.

    python -m benchmarks.throughput [--tasks flat_trot stairs_trot] [--steps 2000]

For every control step the environment takes, its MjData is first copied into a twin
(`mj_copyData`) and advanced by raw `mujoco.mj_step(model, data, n_substeps)` with the same
controls: the physics limit for exactly the states the environment visits. The ratio
ours/raw is the share of time spent in physics (1.0 = no overhead). Prints a table and
writes JSON to benchmarks/results/throughput.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

import mujoco
import numpy as np

import loco_suite


def measure(task: str, steps: int, seed: int = 0) -> dict[str, float]:
    """Times `steps` random-action control steps of ('a1', task) and the raw physics."""
    env = loco_suite.load("a1", task, seed=seed)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    actions = rng.uniform(spec.minimum, spec.maximum, size=(steps, *spec.shape))
    model, data = env.physics.model.ptr, env.physics.data.ptr
    twin = mujoco.MjData(model)
    n_substeps = env.task.timing.n_substeps
    env_s = raw_s = 0.0
    start = time.perf_counter()
    env.reset()
    reset_s = time.perf_counter() - start
    resets = 1
    for action in actions:
        mujoco.mj_copyData(twin, model, data)  # the full state, solver warm start included
        t0 = time.perf_counter()
        timestep = env.step(action)
        env_s += time.perf_counter() - t0
        if timestep.first():  # the step was a reset: nothing to compare
            continue
        twin.ctrl[:] = data.ctrl
        t0 = time.perf_counter()
        mujoco.mj_step(model, twin, n_substeps)
        raw_s += time.perf_counter() - t0
        if timestep.last():
            t0 = time.perf_counter()
            env.reset()
            reset_s += time.perf_counter() - t0
            resets += 1
    return {
        "env_steps_per_s": steps / env_s,
        "raw_steps_per_s": steps / raw_s,
        "ratio": raw_s / env_s,
        "reset_ms": 1e3 * reset_s / resets,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    default_tasks = [t for r, t in loco_suite.ALL_TASKS if t.endswith("_trot")] or ["flat_stand"]
    parser.add_argument("--tasks", nargs="+", default=default_tasks)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--out", default=os.path.join("benchmarks", "results", "throughput.json"))
    args = parser.parse_args()
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"
    print(f"machine: {machine}; one process, random actions, {args.steps} control steps")
    print(f"{'task':<18}{'env steps/s':>12}{'raw steps/s':>12}{'ratio':>8}{'reset ms':>10}")
    results = {}
    for task in args.tasks:
        row = measure(task, args.steps)
        results[task] = row
        print(f"{task:<18}{row['env_steps_per_s']:>12.0f}{row['raw_steps_per_s']:>12.0f}"
              f"{row['ratio']:>8.2f}{row['reset_ms']:>10.2f}")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"machine": machine, "steps": args.steps, "results": results}, f, indent=2)


if __name__ == "__main__":
    main()
