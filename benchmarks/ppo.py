"""End-to-end PPO samples/s and where each iteration's time goes.

    python -m benchmarks.ppo [--task flat_trot] [--workers 1 2] [--torch-threads 1 2]
    python -m benchmarks.ppo --checkpoint agents/pretrained/trot/checkpoint.pt  # the recipe


Runs `agents.train`'s real runner (the `fast` preset unless --preset) without writing files,
and times, per iteration: stepping (`BatchedEnv.step`: the workers' simulation and the
shared-memory exchange, the main process waiting), observation transfer (numpy to torch
tensors, NaN guards, the shared curriculum), policy inference (`PPO.act`), rollout
bookkeeping (storage and episode logs) and learning (returns and the PPO update). The first
`--warmup` iterations are dropped; medians are reported. `--torch-threads` sets the learner
process's intra-op threads (torch's default is one per core). `--checkpoint` continues a
trained policy with the run config saved in it (the shipped one: `make train`'s last stage,
its task config, rollout length, Beta actions and mirror loss): the training workload of a
robot that trots over the courses, whose physics costs 2-3x a falling one's. Then the same
run measures the limit (`benchmarks.physics_limit`): raw `mj_step` replaying the workload
(the checkpoint's exported policy beside it trotting at its curriculum's levels, else random
actions) in one process per core at once, and prints each configuration's samples/s as a
fraction of it. Writes benchmarks/results/ppo.json.
"""

from __future__ import annotations

import agents  # noqa: F401  (first: its OpenMP wait policy must precede torch's import)

# isort: split
import argparse
import contextlib
import dataclasses
import functools
import io
import itertools
import json
import os
import statistics
import time
from collections import defaultdict
from collections.abc import Sequence

import torch

from agents.export import run_config_of
from agents.recipes import thawed
from agents.train import CheckpointingRunner, layout_for, make_env
from agents.train_config import TrainConfig
from benchmarks import write_results
from benchmarks.physics_limit import limit, record
from loco_suite.provenance import describe_machine
from loco_suite.wrappers.batched import WORKER_SPIN_S

PARTS = ("stepping", "transfer", "inference", "bookkeeping", "learning")


class PartTimer:
    """Accumulates wall-clock seconds per named part of an iteration."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)

    def wrap(self, owner: object, method: str, part: str) -> None:
        """Replace owner.method by a timed call that adds its duration to `part`."""
        original = getattr(owner, method)

        @functools.wraps(original)
        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[part] += time.perf_counter() - start

        setattr(owner, method, timed)

    def pop(self) -> dict[str, float]:
        values, self.seconds = dict(self.seconds), defaultdict(float)
        return values


def measure(config: TrainConfig, iterations: int, warmup: int, checkpoint: str | None = None,
            worker_spins_s: Sequence[float] = (WORKER_SPIN_S,)) -> list[dict[str, object]]:
    """Per `worker_spin_s`: median per-iteration seconds of each part, and samples/s, for one
    worker count; the policy starts from `checkpoint` when given. Several spins take turns,
    one iteration each, so the VM's drifting speed slows them alike (`iterations` each)."""
    _, config = layout_for(config)
    env = make_env(config)
    turn = itertools.cycle(worker_spins_s)
    if config.num_workers:
        env.env.worker_spin_s = next(turn)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model
            runner = CheckpointingRunner(env, config.rsl_rl_cfg(run_name="benchmark"), None,
                                         config)
        if checkpoint is not None:
            runner.load(checkpoint)
        timer = PartTimer()
        timer.wrap(env.env, "step", "stepping")
        timer.wrap(env, "step", "vec_env_step")
        timer.wrap(runner.alg, "act", "inference")
        timer.wrap(runner.alg, "process_env_step", "storage")
        timer.wrap(runner.logger, "process_env_step", "episode_logs")
        timer.wrap(runner.alg, "compute_returns", "learning")
        timer.wrap(runner.alg, "update", "learning")
        rows = []
        log = runner.logger.log

        def log_iteration(*args, **kwargs) -> None:
            seconds = timer.pop()
            total = kwargs["collect_time"] + kwargs["learn_time"]
            row = {
                "stepping": seconds["stepping"],
                "transfer": seconds["vec_env_step"] - seconds["stepping"],
                "inference": seconds["inference"],
                "bookkeeping": seconds["storage"] + seconds["episode_logs"],
                "learning": seconds["learning"],
                "total": total,
            }
            row["other"] = total - sum(row[p] for p in PARTS)
            row["worker_spin_s"] = env.env.worker_spin_s
            rows.append(row)
            if config.num_workers:
                env.env.worker_spin_s = next(turn)
            with contextlib.redirect_stdout(io.StringIO()):  # and a block per iteration
                log(*args, **kwargs)

        runner.logger.log = log_iteration
        spins = len(worker_spins_s) if config.num_workers else 1
        runner.learn(spins * (warmup + iterations), init_at_random_ep_len=True)
    finally:
        env.close()
    samples = config.num_envs * config.num_steps_per_env
    results = []
    for spin_s in dict.fromkeys(row["worker_spin_s"] for row in rows):
        kept = [row for row in rows if row["worker_spin_s"] == spin_s][warmup:]
        median = {key: statistics.median(r[key] for r in kept) for key in PARTS + ("other",
                                                                                   "total")}
        results.append({"workers": config.num_workers, "num_envs": config.num_envs,
                        "worker_spin_s": spin_s, "samples_per_iteration": samples,
                        "samples_per_s": samples / median["total"], "median_seconds": median})
    return results


def make_config(args: argparse.Namespace, workers: int, batched: bool) -> TrainConfig:
    """The run config to measure: the command line's, or the checkpoint's own."""
    overrides = {"num_workers": workers, "num_envs": args.num_envs,
                 "num_steps_per_env": args.steps_per_env, "batched_stepping": batched}
    if args.checkpoint is None:
        return TrainConfig.from_preset(args.preset, task=args.task,
                                       task_kwargs=thawed(args.task_kwargs, sequence=tuple),
                                       **overrides)
    return dataclasses.replace(run_config_of(args.checkpoint),
                               **{k: v for k, v in overrides.items() if v is not None})


def workload_limit(config: TrainConfig, checkpoint: str | None, steps: int) -> dict[str, object]:
    """The physics limit of `config`'s workload on all cores (`benchmarks.physics_limit`)."""
    policy, curriculum = None, None
    if checkpoint is not None:
        from agents.policy import POLICY_FILES, load

        folder = os.path.dirname(os.path.abspath(checkpoint))
        if any(os.path.exists(os.path.join(folder, name)) for name in POLICY_FILES):
            policy = load(folder)
        curriculum = torch.load(checkpoint, map_location="cpu",
                                weights_only=False)["infos"].get("curriculum")
    task_kwargs = dict(config.task_kwargs)
    if policy is not None and policy.observes_rear_heightmap:
        task_kwargs["rear_heightmap"] = policy.rear_heightmap
    recording = record(config.task, steps, task_kwargs, policy, curriculum, config.seed)
    processes = os.cpu_count() or 1
    return {"control_steps_per_s": limit(recording, processes), "processes": processes,
            "steps_recorded": steps, "driven_by": "policy" if policy else "random actions"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--task", default="flat_trot")
    parser.add_argument("--preset", default="fast")
    parser.add_argument("--workers", type=int, nargs="+",
                        default=sorted({1, os.cpu_count() or 1}))
    parser.add_argument("--torch-threads", type=int, nargs="+",
                        default=[torch.get_num_threads()])
    parser.add_argument("--num-envs", type=int, default=None)
    parser.add_argument("--steps-per-env", type=int, default=None,
                        help="rollout length per iteration (default: the preset's)")
    parser.add_argument("--task-kwargs", type=json.loads, default=None,
                        help='task config overrides as JSON, as agents.train, e.g. '
                             '{"timing": {"physics_timestep_s": 0.0025}}')
    parser.add_argument("--stepping", nargs="+", default=["batched", "alone"],
                        choices=["batched", "alone"],
                        help="sub-envs as one LocomotionBatch per worker, or each alone")
    parser.add_argument("--checkpoint", default=None,
                        help="continue this agents.train checkpoint with its saved run config "
                             "(--task, --preset and --task-kwargs are then ignored)")
    parser.add_argument("--worker-spin-s", type=float, nargs="+", default=[WORKER_SPIN_S],
                        help="BatchedEnv.worker_spin_s values (s) that take turns, one "
                             "iteration each")
    parser.add_argument("--limit-steps", type=int, default=400,
                        help="control steps of the workload recorded for the physics limit "
                             "(0: skip it)")
    parser.add_argument("--iterations", type=int, default=12)
    parser.add_argument("--warmup", type=int, default=3)
    parser.add_argument("--out", default=os.path.join("benchmarks", "results", "ppo.json"))
    args = parser.parse_args()
    machine = describe_machine()
    workload = (f"checkpoint {args.checkpoint} with its run config" if args.checkpoint else
                f"task {args.task} {args.task_kwargs or ''}; preset {args.preset}")
    print(f"machine: {machine}; {workload}; medians of {args.iterations} iterations after "
          f"{args.warmup} warm-up")
    header = "".join(f"{p:>12}" for p in (*PARTS, "other", "total"))
    print(f"{'stepping':>9}{'workers':>8}{'threads':>8}{'spin ms':>8}{'envs':>6}"
          f"{'samples/s':>11}{header}   (seconds per iteration)")
    results = []
    for threads, workers, stepping in itertools.product(args.torch_threads, args.workers,
                                                        args.stepping):
        torch.set_num_threads(threads)
        config = make_config(args, workers, stepping == "batched")
        for measured in measure(config, args.iterations, args.warmup, args.checkpoint,
                                args.worker_spin_s):
            result = {"stepping": stepping, "torch_threads": threads, **measured}
            results.append(result)
            seconds = result["median_seconds"]
            cells = "".join(f"{seconds[p]:>12.3f}" for p in (*PARTS, "other", "total"))
            print(f"{stepping:>9}{workers:>8}{threads:>8}{1e3 * result['worker_spin_s']:>8.1f}"
                  f"{result['num_envs']:>6}{result['samples_per_s']:>11.0f}{cells}")
    physics = None
    if args.limit_steps > 0:
        physics = workload_limit(make_config(args, 0, True), args.checkpoint, args.limit_steps)
        print(f"physics limit: {physics['control_steps_per_s']:.0f} control steps/s, raw mj_step "
              f"on {physics['processes']} processes at once ({physics['driven_by']})")
        for result in results:
            result["fraction_of_physics_limit"] = (result["samples_per_s"]
                                                   / physics["control_steps_per_s"])
            print(f"  {result['stepping']}, {result['workers']} workers, "
                  f"{result['torch_threads']} threads: {result['samples_per_s']:.0f} samples/s "
                  f"= {result['fraction_of_physics_limit']:.2f} of it")
    write_results(args.out, machine, task=args.task, task_kwargs=args.task_kwargs,
                  preset=args.preset, checkpoint=args.checkpoint, results=results,
                  physics_limit=physics)


if __name__ == "__main__":
    main()
