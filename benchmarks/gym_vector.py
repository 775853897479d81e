"""Gymnasium vector envs of one task: ours (`GymVectorEnv`) against Gymnasium's own.

    python -m benchmarks.gym_vector [--task stairs_trot] [--envs 16 64] [--seconds 5]

For each number of sub-envs, samples/s (sub-env control steps per second) of
`gymnasium.make_vec(id, num_envs)` with random actions, autoresets included:
- "sync": Gymnasium's `SyncVectorEnv` of `GymEnv(flatten=True)`s, one process;
- "async": Gymnasium's `AsyncVectorEnv`, one process per sub-env (shared memory);
- "ours Nw": `GymVectorEnv` (the suite's vector entry point) with N worker processes, each
  stepping its share as one `LocomotionBatch`.
All give the same observations (tests/test_gym_vector.py). The ratios compare like with like:
ours with one worker against sync (one process stepping), ours with all cores against async.
Prints a table and writes JSON to benchmarks/results/gym_vector.json.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium
import numpy as np

import loco_suite.gym as loco_gym
from benchmarks import write_results
from loco_suite.provenance import describe_machine


def samples_per_s(envs: gymnasium.vector.VectorEnv, seconds: float, seed: int = 0) -> float:
    """Sub-env steps per second over `seconds` of random actions (after 20 warm-up steps)."""
    rng = np.random.default_rng(seed)
    low, high = envs.action_space.low, envs.action_space.high

    def step() -> None:
        envs.step(rng.uniform(low, high).astype(np.float32))

    envs.reset(seed=seed)
    for _ in range(20):
        step()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        step()
        steps += 1
    return steps * envs.num_envs / (time.perf_counter() - start)


def measure(task: str, num_envs: int, workers: list[int], seconds: float
            ) -> dict[str, float]:
    """samples/s of each vectoriser for `num_envs` sub-envs of ("a1", task)."""
    makers = {"sync": dict(vectorization_mode="sync", vector_kwargs={}),
              "async": dict(vectorization_mode="async", vector_kwargs={"context": "forkserver"})}
    makers.update({f"ours {w}w": dict(vectorization_mode="vector_entry_point", num_workers=w)
                   for w in workers})
    results = {}
    for name, kwargs in makers.items():
        flatten = {} if name.startswith("ours") else {"flatten": True}
        envs = loco_gym.make_vec("a1", task, num_envs, **kwargs, **flatten)
        try:
            results[name] = samples_per_s(envs, seconds)
        finally:
            envs.close()
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="stairs_trot")
    parser.add_argument("--envs", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    parser.add_argument("--seconds", type=float, default=5.0)
    parser.add_argument("--out", default="benchmarks/results/gym_vector.json")
    args = parser.parse_args()
    workers = sorted(set(args.workers))
    machine = describe_machine()
    print(f"machine: {machine}; {args.task}, random actions, samples/s over {args.seconds:g} s")
    results = {}
    for num_envs in args.envs:
        row = results[num_envs] = measure(args.task, num_envs, workers, args.seconds)
        row["ours 1w / sync"] = row[f"ours {workers[0]}w"] / row["sync"]
        row[f"ours {workers[-1]}w / async"] = row[f"ours {workers[-1]}w"] / row["async"]
        print(f"{num_envs:5d} envs  " + "  ".join(f"{k} {v:,.2f}" if "/" in k else
                                                  f"{k} {v:,.0f}" for k, v in row.items()))
    write_results(args.out, machine, task=args.task, seconds=args.seconds, results=results)


if __name__ == "__main__":
    main()
