"""`make demo`: a viewer-free rollout, printing what happened."""

from __future__ import annotations

import argparse
import time

import numpy as np

import loco_suite


def run_stand_demo(seed: int = 0) -> dict[str, float]:
    """Rolls out `flat_stand` with small random actions; returns summary numbers."""
    env = loco_suite.load("a1", "flat_stand", seed=seed)
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    timestep = env.reset()
    steps, total_reward = 0, 0.0
    start = time.perf_counter()
    while not timestep.last():
        action = 0.1 * rng.uniform(spec.minimum, spec.maximum)
        timestep = env.step(action)
        total_reward += timestep.reward
        steps += 1
    elapsed = time.perf_counter() - start
    trunk = env.physics.bind(env.task.walker.root_body)
    tilt_deg = float(np.degrees(np.arccos(np.clip(trunk.xmat[8], -1.0, 1.0))))
    return {
        "steps": steps,
        "episode_return": total_reward,
        "base_height_m": float(trunk.xpos[2]),
        "tilt_deg": tilt_deg,
        "steps_per_s": steps / elapsed,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    result = run_stand_demo(args.seed)
    print("flat_stand, random actions (10% of range):")
    for key, value in result.items():
        print(f"  {key:>15}: {value:.3f}" if isinstance(value, float) else f"  {key:>15}: {value}")


if __name__ == "__main__":
    main()
