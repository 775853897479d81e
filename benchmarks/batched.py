"""Batched-env throughput: samples/s against sub-envs and workers, reset cost, memory.

    python -m benchmarks.batched [--task flat_trot] [--envs 8 32 128] [--workers 1 2]
                                 [--stepping batched alone]

For each (N sub-envs, W workers, stepping) it steps `BatchedEnv` with random actions and the
training's observation groups for a fixed time
and reports samples/s next to one in-process environment stepped alone (the 1-core
reference), so the ratios are measured in one run. Memory per sub-env is the growth of the
resident set of one process building 16 environments. Writes benchmarks/results/batched.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import time

import numpy as np

import loco_suite
from agents import observation_groups
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory


def single_env_rate(task: str, seconds: float) -> float:
    env = loco_suite.load("a1", task, seed=0)
    env.reset()
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        timestep = env.step(rng.uniform(spec.minimum, spec.maximum) * 0.3)
        if timestep.last():
            env.reset()
        steps += 1
    return steps / (time.perf_counter() - start)


def batched_rate(task: str, num_envs: int, workers: int, seconds: float, stepping: str
                 ) -> float:
    """Samples/s of `BatchedEnv` with the training's observation groups; "batched" steps
    each worker's share as one `LocomotionBatch`, "alone" each sub-env by itself."""
    functions = {"observation_fn": observation_groups.policy_and_privileged,
                 "info_fn": observation_groups.step_log}
    if stepping == "batched":
        functions["batch_fns"] = observation_groups.BATCH_FUNCTIONS
    with BatchedEnv(TaskFactory("a1", task), num_envs, seed=0, num_workers=workers,
                    **functions) as env:
        rng = np.random.default_rng(0)
        low, high = env.action_low, env.action_high
        env.step(rng.uniform(low, high, (num_envs, env.num_actions)) * 0.3)  # warm up
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            env.step(rng.uniform(low, high, (num_envs, env.num_actions)) * 0.3)
            steps += 1
        return steps * num_envs / (time.perf_counter() - start)


def reset_and_memory(task: str, count: int = 16) -> dict[str, float]:
    before_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    envs = [loco_suite.load("a1", task, seed=i) for i in range(count)]
    for env in envs:
        env.reset()
    after_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    start = time.perf_counter()
    for env in envs:
        env.reset()
    reset_ms = 1e3 * (time.perf_counter() - start) / count
    return {"reset_ms": reset_ms, "memory_mb_per_env": (after_kb - before_kb) / 1024 / count}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--task", default="flat_trot")
    parser.add_argument("--envs", type=int, nargs="+", default=[8, 32, 128, 256])
    parser.add_argument("--workers", type=int, nargs="+",
                        default=sorted({1, 2, os.cpu_count() or 1}))
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--stepping", nargs="+", default=["batched", "alone"],
                        choices=["batched", "alone"])
    parser.add_argument("--out", default=os.path.join("benchmarks", "results", "batched.json"))
    args = parser.parse_args()
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    reference = single_env_rate(args.task, args.seconds)
    print(f"machine: {machine}; task {args.task}; one env in-process: {reference:.0f} samples/s")
    print(f"{'stepping':>9}{'envs':>6}{'workers':>9}{'samples/s':>11}{'vs 1 env':>10}")
    rows = []
    for num_envs in args.envs:
        for stepping in args.stepping:
            for workers in args.workers:
                rate = batched_rate(args.task, num_envs, workers, args.seconds, stepping)
                rows.append({"stepping": stepping, "envs": num_envs, "workers": workers,
                             "samples_per_s": rate, "ratio_to_single_env": rate / reference})
                print(f"{stepping:>9}{num_envs:>6}{workers:>9}{rate:>11.0f}"
                      f"{rate / reference:>10.2f}")
    extra = reset_and_memory(args.task)
    print(f"reset {extra['reset_ms']:.2f} ms, memory {extra['memory_mb_per_env']:.1f} MB/env")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"machine": machine, "task": args.task, "single_env_samples_per_s": reference,
                   "rows": rows, **extra}, f, indent=2)


if __name__ == "__main__":
    main()
