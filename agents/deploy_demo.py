"""Sim-in-the-loop deploy demo: a shipped policy driven through `loco_suite.deploy` alone.

The A1 on 7 cm stairs gets its joint targets only from `loco_suite.deploy.Controller` (ONNX,
no torch), seeing a robot's sensors and an elevation map, under 0-20 ms of latency; per latency:
falls, stairs crossed, contact similarity and velocity RMSE.

    python -m agents.deploy_demo [--policy agents/pretrained/trot] [--seeds 3]
                                 [--latency-ms 0 10 20] [--heightmap rays] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os

import numpy as np

import loco_suite
from agents.evaluation.trajectory_metrics import hamming_similarity, velocity_rmse
from agents.policy import SHIPPED_POLICY
from loco_suite.arenas.terrain_configs import StairsConfig
from loco_suite.deploy import Controller, ControllerConfig, OnnxPolicy
from loco_suite.deploy.sim_loop import HEIGHTMAP_SOURCES, SimLoop, SimTrace
from loco_suite.tasks.commands import Command, to_yaw_frame

COMMAND = Command(frequency_hz=2.0, speed_mps=0.6)
STAIRS = StairsConfig(rise_m=0.07)
DURATION_S = 11.0
"""Long enough at the command's speed to cross the first flight of stairs up and down."""
SETTLE_S = 1.0
"""The start-up left out of the similarity and velocity metrics."""
PHYSICS_STEP_MS = 1.0


def run(policy_dir: str, latency_ms: float, seed: int,
        heightmap: str = "elevation") -> dict[str, float | bool]:
    """One run of the policy in `policy_dir` through the deploy controller."""
    config = ControllerConfig.from_manifest(policy_dir)
    env = loco_suite.load("a1", "stairs_trot", seed=seed, noise_scale=0.0, command=COMMAND,
                          terrain_config=STAIRS, rear_heightmap=config.rear_heightmap,
                          steering_time_constant_s=config.steering_time_constant_s,
                          actions=config.actions, kp_nm_per_rad=config.kp_nm_per_rad)
    controller = Controller(OnnxPolicy(os.path.join(policy_dir, "policy.onnx")), config)
    steps = int(round(latency_ms / PHYSICS_STEP_MS))
    loop = SimLoop(env, controller, observation_latency_steps=steps // 2,
                   action_latency_steps=steps - steps // 2, heightmap=heightmap)
    trace = loop.run(COMMAND, int(round(DURATION_S / env.task.config.timing.control_timestep_s)))
    return summary(trace, env.task.arena.obstacle_intervals_x()[0][1])


def summary(trace: SimTrace, stairs_end_x_m: float) -> dict[str, float | bool]:
    """A run's outcome and tracking after `SETTLE_S`."""
    settled = trace.time_s >= SETTLE_S
    forward = to_yaw_frame(trace.base_velocity_mps[:, :2], trace.yaw_rad)[:, 0]
    return {"fell": trace.fell,
            "crossed_stairs": bool(trace.base_position_m[-1, 0] > stairs_end_x_m),
            "hamming": hamming_similarity(trace.reference_contacts[settled],
                                          trace.foot_contacts[settled], axis=None),
            "velocity_rmse_mps": velocity_rmse(forward[settled], COMMAND.speed_mps)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default=SHIPPED_POLICY, help="a folder with policy.onnx "
                        "and manifest.json")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--latency-ms", type=float, nargs="+", default=[0.0, 10.0, 20.0])
    parser.add_argument("--heightmap", default="elevation", choices=HEIGHTMAP_SOURCES,
                        help="the elevation map (default) or MuJoCo's ray cast")
    parser.add_argument("--out", help="folder for deploy.json")
    args = parser.parse_args()
    results = {}
    print(f"{'latency':>8} {'falls':>6} {'crossed':>8} {'Hamming':>8} {'v RMSE m/s':>11}")
    for latency in args.latency_ms:
        runs = [run(args.policy, latency, seed, args.heightmap) for seed in range(args.seeds)]
        row = {"falls": sum(r["fell"] for r in runs),
               "crossed": sum(r["crossed_stairs"] for r in runs), "runs": len(runs),
               "hamming": float(np.mean([r["hamming"] for r in runs])),
               "velocity_rmse_mps": float(np.mean([r["velocity_rmse_mps"] for r in runs]))}
        results[f"{latency:g}"] = row
        print(f"{latency:>6g}ms {row['falls']:>4}/{len(runs)} {row['crossed']:>6}/{len(runs)} "
              f"{row['hamming']:>8.3f} {row['velocity_rmse_mps']:>11.3f}")
    if args.out:
        os.makedirs(args.out, exist_ok=True)
        with open(os.path.join(args.out, "deploy.json"), "w") as f:
            json.dump({"policy": args.policy, "command": vars(COMMAND),
                       "heightmap": args.heightmap, "latency_ms": results},
                      f, indent=2)


if __name__ == "__main__":
    main()
