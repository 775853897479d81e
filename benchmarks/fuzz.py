"""Long fuzz outside CI: `python -m benchmarks.fuzz --steps 10000`.

Random tasks, commands, noise scales and actions (a share of them NaN, +-inf or 1e6), episodes
restarted on termination; counts steps, episodes, sanitised actions, divergences and any
non-finite observation or reward (there must be none).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

import loco_suite
from loco_suite.tasks.commands import MAX_FREQUENCY_HZ, MAX_SPEED_MPS, Command

HOSTILE = np.array([np.nan, np.inf, -np.inf, 1e6, -1e6])


def fuzz(steps: int, seed: int, steps_per_env: int = 500) -> dict:
    rng = np.random.default_rng(seed)
    tasks = [t for r, t in loco_suite.ALL_TASKS]
    counts = {"steps": 0, "episodes": 0, "environments": 0, "hostile_actions": 0,
              "sanitised_actions": 0, "divergences": 0, "non_finite": 0}
    start = time.perf_counter()
    while counts["steps"] < steps:
        task = str(rng.choice(tasks))
        kwargs = {}
        if task != "flat_stand":
            kwargs = {"noise_scale": float(rng.uniform(0, 25)),
                      "command": Command(float(rng.uniform(0.3, MAX_FREQUENCY_HZ)),
                                         float(rng.uniform(0, MAX_SPEED_MPS)))}
        env = loco_suite.load("a1", task, seed=int(rng.integers(2**31)), **kwargs)
        counts["environments"] += 1
        timestep = env.reset()
        for _ in range(min(steps_per_env, steps - counts["steps"])):
            action = rng.uniform(-3, 3, 12)
            if rng.random() < 0.2:
                mask = rng.random(12) < 0.5
                action[mask] = rng.choice(HOSTILE, mask.sum())
                counts["hostile_actions"] += 1
            timestep = env.step(action)
            counts["steps"] += 1
            values = [timestep.reward, *timestep.observation.values()]
            counts["non_finite"] += int(not all(np.isfinite(v).all() for v in values))
            if timestep.last():
                task_obj = env.task
                counts["sanitised_actions"] += getattr(task_obj, "num_sanitised_actions", 0)
                counts["divergences"] += int(getattr(task_obj, "diverged", False))
                counts["episodes"] += 1
                timestep = env.reset()
        env.close()
    counts["seconds"] = round(time.perf_counter() - start, 1)
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    result = fuzz(args.steps, args.seed)
    print(json.dumps(result, indent=2))
    if result["non_finite"]:
        raise SystemExit("non-finite observations or rewards were produced")


if __name__ == "__main__":
    main()
