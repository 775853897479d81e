"""Where one composer env's control step goes: wall time per phase, no profiler.

    python -m benchmarks.env_phases [--tasks flat_trot stairs_trot] [--steps 3000]

`benchmarks.throughput` gives one env's steps/s against raw `mj_step`; this splits the env's
step into composer's phases by timing each hook with `time.perf_counter` (a profiler inflates
Python several-fold and so misplaces the balance): the task's `before_step` (action pipeline,
PD targets, cube throws), `step_physics` (of it `mj_step` itself), `after_step` (rewards,
command, CPG reference), the observation update, termination and discount, and composer's
remainder. Random actions from seed 0; the first `--warmup` steps are not counted. Prints
us per step and writes JSON to benchmarks/results/env_phases.json.
"""

from __future__ import annotations

import argparse
import collections
import time
from collections.abc import Callable

import mujoco
import numpy as np

import loco_suite
from benchmarks import write_results
from loco_suite.provenance import describe_machine
from loco_suite.simulation import physics_stepping

TASK_PHASES = ("before_step", "step_physics", "after_step", "should_terminate_episode",
               "get_discount", "get_reward")


def _timed(seconds: collections.defaultdict, key: str, function: Callable) -> Callable:
    def timed(*args, **kwargs):
        start = time.perf_counter()
        result = function(*args, **kwargs)
        seconds[key] += time.perf_counter() - start
        return result
    return timed


class _TimedMujoco:
    """Stands in for the `mujoco` module inside `physics_stepping`, timing `mj_step`."""

    def __init__(self, seconds: collections.defaultdict) -> None:
        self.mj_step = _timed(seconds, "mj_step", mujoco.mj_step)

    def __getattr__(self, name: str):
        return getattr(mujoco, name)


def measure(task: str, steps: int, warmup: int) -> dict[str, float]:
    """us per control step of each phase of ("a1", task), one env, random actions."""
    env = loco_suite.load("a1", task, seed=0)
    seconds: collections.defaultdict = collections.defaultdict(float)
    for name in TASK_PHASES:
        setattr(env.task, name, _timed(seconds, name, getattr(env.task, name)))
    env.reset()
    updater = env._observation_updater  # composer builds it once (no recompile per episode)
    updater.update = _timed(seconds, "observation update", updater.update)
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    actions = rng.uniform(spec.minimum, spec.maximum, (warmup + steps, *spec.shape))
    original = physics_stepping.mujoco
    physics_stepping.mujoco = _TimedMujoco(seconds)
    try:
        total = 0.0
        for index, action in enumerate(actions):
            if index == warmup:
                seconds.clear()
            start = time.perf_counter()
            timestep = env.step(action)
            if index >= warmup:
                total += time.perf_counter() - start
            if timestep.last():
                env.reset()
    finally:
        physics_stepping.mujoco = original
    us = {key: value / steps * 1e6 for key, value in seconds.items()}
    us["step_physics"] -= us["mj_step"]  # its own share: the touch history, ground fractions
    us["env.step"] = total / steps * 1e6
    us["composer's remainder"] = us["env.step"] - sum(
        value for key, value in us.items() if key != "env.step")
    us["mj_step / env.step"] = us["mj_step"] / us["env.step"]
    return us


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", nargs="+", default=["flat_trot", "stairs_trot"])
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--warmup", type=int, default=300)
    parser.add_argument("--out", default="benchmarks/results/env_phases.json")
    args = parser.parse_args()
    machine = describe_machine()
    print(f"machine: {machine}; one env, random actions, us per control step")
    results = {task: measure(task, args.steps, args.warmup) for task in args.tasks}
    keys = list(next(iter(results.values())))
    print(f"{'phase':28s}" + "".join(f"{task:>18s}" for task in args.tasks))
    for key in keys:
        print(f"{key:28s}" + "".join(f"{results[task][key]:18.2f}" for task in args.tasks))
    write_results(args.out, machine, steps=args.steps, results=results)


if __name__ == "__main__":
    main()
