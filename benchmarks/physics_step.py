"""Does training at a coarser physics step and evaluating at the paper's 1 ms lose gait quality?

    python -m benchmarks.physics_step [--steps-ms 1 2.5] [--iterations 400] [--seeds 5]

For each physics step it trains `flat_trot` from scratch with the same seed, preset and
iteration count (`agents.train`, control stays at 25 ms, so 2.5 ms is 10 substeps), then
evaluates every policy with the gait-tracking experiment (1.5 / 2.0 / 2.5 Hz at 0.6 m/s) on
the standard 1 ms environment. Reported per step: training samples/s and wall-clock, Hamming
similarity and velocity RMSE at 1 ms, and the Hamming loss against the 1 ms run. 2 ms is not
offered: 25 ms is not an integer number of 2 ms substeps. Writes
benchmarks/results/physics_step.json; run directories go to runs/physics_step/.
"""

from __future__ import annotations

import argparse
import os

from agents.evaluation.flat import (
    GaitTrackingConfig,
    VelocityTrackingConfig,
    gait_tracking,
    velocity_tracking,
)
from agents.evaluation.runner import Runner
from agents.train import train
from agents.train_config import TrainConfig
from benchmarks import write_results
from loco_suite.provenance import describe_machine

HAMMING_LOSS_LIMIT = 0.02
"""The largest Hamming loss (absolute) at which a coarser training step is worth offering."""


def train_at(step_s: float, iterations: int, seed: int, out_dir: str) -> dict[str, object]:
    config = TrainConfig.from_preset("fast", task="flat_trot", iterations=iterations, seed=seed,
                                     task_kwargs={"timing": {"physics_timestep_s": step_s}},
                                     save_interval=max(iterations, 1))
    log_dir = os.path.join(out_dir, f"dt_{step_s * 1e3:g}ms")
    summary = train(config, log_dir)
    summary["log_dir"] = log_dir
    summary["samples_per_s"] = summary["samples"] / summary["wall_clock_s_this_session"]
    return summary


def evaluate_at_1ms(policy_dir: str, seeds: int) -> dict[str, float]:
    with Runner(policy_dir, workers=None, progress=False) as runner:
        gait = gait_tracking(GaitTrackingConfig(seeds=seeds), runner)["metrics"]
        velocity = velocity_tracking(
            VelocityTrackingConfig(seeds=seeds, frequencies_hz=(2.0,), speeds_mps=(0.6,)),
            runner)["metrics"]
    return {"hamming": gait["hamming"], "hamming_2hz": gait["2.0Hz"]["hamming"],
            "velocity_rmse_mps": velocity["rmse_mps"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps-ms", type=float, nargs="+", default=[1.0, 2.5])
    parser.add_argument("--iterations", type=int, default=400)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--runs", default=os.path.join("runs", "physics_step"))
    parser.add_argument("--out", default=os.path.join("benchmarks", "results",
                                                      "physics_step.json"))
    args = parser.parse_args()
    if 1.0 not in args.steps_ms:
        parser.error("--steps-ms must include 1 (the reference the loss is measured against)")
    rows = {}
    for step_ms in args.steps_ms:
        summary = train_at(step_ms * 1e-3, args.iterations, args.seed, args.runs)
        rows[step_ms] = {"train": summary, "eval_1ms": evaluate_at_1ms(summary["log_dir"],
                                                                      args.seeds)}
    reference = rows[1.0]["eval_1ms"]["hamming"]
    machine = describe_machine()
    print(f"machine: {machine}; flat_trot, fast preset, {args.iterations} iterations per step; "
          f"evaluated at 1 ms over {args.seeds} seeds")
    print(f"{'step ms':>8}{'samples/s':>11}{'train s':>9}{'Hamming':>9}{'loss':>8}"
          f"{'v RMSE':>8}  offer")
    for step_ms, row in rows.items():
        loss = reference - row["eval_1ms"]["hamming"]
        row["hamming_loss"] = loss
        row["offered"] = step_ms == 1.0 or loss < HAMMING_LOSS_LIMIT
        print(f"{step_ms:>8g}{row['train']['samples_per_s']:>11.0f}"
              f"{row['train']['wall_clock_s_this_session']:>9.0f}"
              f"{row['eval_1ms']['hamming']:>9.3f}{loss:>8.3f}"
              f"{row['eval_1ms']['velocity_rmse_mps']:>8.3f}  {'yes' if row['offered'] else 'no'}")
    write_results(args.out, machine, iterations=args.iterations, seeds=args.seeds,
                  rows={f"{k:g}ms": v for k, v in rows.items()})


if __name__ == "__main__":
    main()
