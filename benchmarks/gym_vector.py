"""Gymnasium vector envs of one task: ours (`GymVectorEnv`) against Gymnasium's own.

    python -m benchmarks.gym_vector [--task stairs_trot] [--envs 16 64] [--steps 200]

For each number of sub-envs, the median of `--repeats` runs of samples/s (sub-env control
steps per second) of `gymnasium.make_vec(id, num_envs)`, each run `--steps` vector steps from
`reset(seed=0)` with the same random actions, autoresets included. Every vectoriser then
steps the very same trajectories (they observe alike): the same physics and the same resets.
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

import loco_suite.wrappers.gym_registration as loco_gym
from benchmarks import write_results
from loco_suite.provenance import describe_machine


def samples_per_s(envs: gymnasium.vector.VectorEnv, steps: int, seed: int = 0) -> float:
    """Sub-env steps per second over `steps` vector steps of random actions drawn from
    `seed`, from `reset(seed=seed)` (the reset is not timed)."""
    rng = np.random.default_rng(seed)
    low, high = envs.action_space.low, envs.action_space.high
    actions = [rng.uniform(low, high).astype(np.float32) for _ in range(steps)]
    envs.reset(seed=seed)
    start = time.perf_counter()
    for action in actions:
        envs.step(action)
    return steps * envs.num_envs / (time.perf_counter() - start)


def measure(task: str, num_envs: int, workers: list[int], steps: int, repeats: int
            ) -> dict[str, float]:
    """Median samples/s of each vectoriser for `num_envs` sub-envs of ("a1", task), the
    vectorisers taken in turn in each of `repeats` rounds (the VM's speed drifts)."""
    makers = {"sync": dict(vectorization_mode="sync"),
              "async": dict(vectorization_mode="async", vector_kwargs={"context": "forkserver"})}
    makers.update({f"ours {w}w": dict(vectorization_mode="vector_entry_point", num_workers=w)
                   for w in workers})
    runs: dict[str, list[float]] = {name: [] for name in makers}
    for _ in range(repeats):
        for name, kwargs in makers.items():
            flatten = {} if name.startswith("ours") else {"flatten": True}
            envs = loco_gym.make_vec("a1", task, num_envs, **kwargs, **flatten)
            try:
                runs[name].append(samples_per_s(envs, steps))
            finally:
                envs.close()
    return {name: float(np.median(values)) for name, values in runs.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--task", default="stairs_trot")
    parser.add_argument("--envs", type=int, nargs="+", default=[16, 64])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, os.cpu_count() or 1])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default="benchmarks/results/gym_vector.json")
    args = parser.parse_args()
    workers = sorted(set(args.workers))
    machine = describe_machine()
    print(f"machine: {machine}; {args.task}, random actions, median samples/s of "
          f"{args.repeats} runs of {args.steps} steps")
    results = {}
    for num_envs in args.envs:
        row = results[num_envs] = measure(args.task, num_envs, workers, args.steps, args.repeats)
        row["ours 1w / sync"] = row[f"ours {workers[0]}w"] / row["sync"]
        row[f"ours {workers[-1]}w / async"] = row[f"ours {workers[-1]}w"] / row["async"]
        print(f"{num_envs:5d} envs  " + "  ".join(f"{k} {v:,.2f}" if "/" in k else
                                                  f"{k} {v:,.0f}" for k, v in row.items()))
    write_results(args.out, machine, task=args.task, steps=args.steps, repeats=args.repeats,
                  results=results)


if __name__ == "__main__":
    main()
