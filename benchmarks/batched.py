"""Batched-env throughput: samples/s against sub-envs and workers, reset cost, memory.

    python -m benchmarks.batched [--task flat_trot] [--envs 8 32 128] [--workers 1 2]
                                 [--stepping batched alone] [--repeats 3]

For each (N sub-envs, W workers, stepping) it steps `BatchedEnv` with random actions and the
training's observation groups for a fixed time
and reports samples/s next to one in-process environment stepped alone (the 1-core
reference), so the ratios are measured in one run. The workers' scaling (W workers against
the fewest) is set beside the machine's own for the same physics: the sub-envs' states right
before each physics call are recorded once, and W processes replay their shares of them with
raw `mj_step` (`raw_physics_rate`), no Python task, observation or exchange. Each repeat
measures every configuration and its raw replay back to back, so the VM's drifting speed
(up to 1.5x within minutes here) slows both alike; the table gives the medians of the
repeats' ratios. Memory per sub-env is the growth of the resident set of one process
building 16 environments. Writes benchmarks/results/batched.json.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import resource
import time

import mujoco
import numpy as np

import loco_suite
from agents import observation_groups
from benchmarks.throughput import StateBeforePhysics
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

RANDOM_ACTION_SCALE = 0.3
"""Random actions are uniform over this fraction of the action range (the robots stay up
longer than with the full range)."""


def single_env_rate(task: str, seconds: float) -> float:
    env = loco_suite.load("a1", task, seed=0)
    env.reset()
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        timestep = env.step(rng.uniform(spec.minimum, spec.maximum) * RANDOM_ACTION_SCALE)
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
        shape = (num_envs, env.num_actions)
        env.step(rng.uniform(low, high, shape) * RANDOM_ACTION_SCALE)  # warm up
        steps, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            env.step(rng.uniform(low, high, shape) * RANDOM_ACTION_SCALE)
            steps += 1
        return steps * num_envs / (time.perf_counter() - start)


class RecordedPhysics:
    """The MuJoCo state of each of `num_envs` sub-envs right before each of its physics calls
    (`StateBeforePhysics`; controls included), over `steps` batch steps of random actions as
    `batched_rate` takes them (sub-env i seeded `seed + i`, as `BatchedEnv` seeds it)."""

    def __init__(self, task: str, num_envs: int, steps: int, seed: int = 0) -> None:
        batch = LocomotionBatch([loco_suite.load("a1", task, seed=seed + i)
                                 for i in range(num_envs)])
        before = [StateBeforePhysics(env) for env in batch.envs]
        self.models = [env.physics.model.ptr for env in batch.envs]
        self.n_substeps = batch.envs[0].task.timing.n_substeps
        self.states = [np.empty((steps, b.state.size)) for b in before]
        spec = batch.envs[0].action_spec()
        rng = np.random.default_rng(seed)
        for k in range(steps):
            actions = rng.uniform(spec.minimum, spec.maximum, (num_envs, *spec.shape))
            result = batch.step(actions * RANDOM_ACTION_SCALE)
            for i, b in enumerate(before):
                self.states[i][k] = b.state
            for i in np.flatnonzero(result.last):
                batch.reset(int(i))


def _replay_share(recorded: RecordedPhysics, share: np.ndarray, seconds: float, barrier,
                  results) -> None:
    """Replays sub-envs `share` of `recorded` with raw `mj_step`, cycling through the steps,
    for `seconds` once every process is ready; puts the control steps per second done."""
    datas = [mujoco.MjData(recorded.models[i]) for i in share]
    state = mujoco.mjtState.mjSTATE_INTEGRATION
    num_steps = recorded.states[0].shape[0]
    barrier.wait()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        k = (steps // len(share)) % num_steps
        for i, data in zip(share, datas, strict=True):
            model = recorded.models[i]
            mujoco.mj_setState(model, data, recorded.states[i][k], state)
            mujoco.mj_step(model, data, recorded.n_substeps)
        steps += len(share)
    results.put(steps / (time.perf_counter() - start))


def raw_physics_rate(recorded: RecordedPhysics, processes: int, seconds: float) -> float:
    """Control steps/s of the recorded physics replayed in `processes` processes at once,
    the sub-envs shared among them as `BatchedEnv` shares them among its workers: the
    machine's own limit for the workers' scaling."""
    context = multiprocessing.get_context("fork")  # the children inherit the recording
    barrier, results = context.Barrier(processes), context.Queue()
    shares = np.array_split(np.arange(len(recorded.models)), processes)
    children = [context.Process(target=_replay_share,
                                args=(recorded, share, seconds, barrier, results))
                for share in shares]
    for child in children:
        child.start()
    total = sum(results.get() for _ in children)
    for child in children:
        child.join()
    return total


def scaling_table(rows: list[dict], base_workers: int) -> list[dict]:
    """Per (envs, stepping, workers > base): the median over repeats of ours W/base, raw W/base
    and their quotient (1.0: our workers scale as the machine does)."""
    by_key: dict[tuple, dict[int, list[dict]]] = {}
    for row in rows:
        key = (row["envs"], row["stepping"])
        by_key.setdefault(key, {}).setdefault(row["repeat"], []).append(row)
    table = []
    for (envs, stepping), repeats in by_key.items():
        workers = sorted({r["workers"] for rs in repeats.values() for r in rs} - {base_workers})
        for w in workers:
            ours, raw = [], []
            for rs in repeats.values():
                at = {r["workers"]: r for r in rs}
                ours.append(at[w]["samples_per_s"] / at[base_workers]["samples_per_s"])
                raw.append(at[w]["raw_steps_per_s"] / at[base_workers]["raw_steps_per_s"])
            quotient = [o / r for o, r in zip(ours, raw, strict=True)]
            table.append({"envs": envs, "stepping": stepping, "workers": w,
                          "base_workers": base_workers, "ours_x": float(np.median(ours)),
                          "raw_x": float(np.median(raw)),
                          "of_machine": float(np.median(quotient))})
    return table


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
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--record-steps", type=int, default=100,
                        help="batch steps of recorded physics for the raw replay")
    parser.add_argument("--out", default=os.path.join("benchmarks", "results", "batched.json"))
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1 (got {args.repeats})")
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    reference = single_env_rate(args.task, args.seconds)
    print(f"machine: {machine}; task {args.task}; one env in-process: {reference:.0f} samples/s")
    extra = reset_and_memory(args.task)  # first: the resident set's peak is still one env's
    print(f"reset {extra['reset_ms']:.2f} ms, memory {extra['memory_mb_per_env']:.1f} MB/env")
    print(f"{'repeat':>6}{'stepping':>9}{'envs':>6}{'workers':>9}{'samples/s':>11}"
          f"{'vs 1 env':>10}{'raw steps/s':>13}")
    rows = []
    for num_envs in args.envs:
        recorded = RecordedPhysics(args.task, num_envs, args.record_steps)
        for repeat in range(args.repeats):
            for stepping in args.stepping:
                for workers in args.workers:
                    rate = batched_rate(args.task, num_envs, workers, args.seconds, stepping)
                    raw = raw_physics_rate(recorded, workers, args.seconds)
                    rows.append({"repeat": repeat, "stepping": stepping, "envs": num_envs,
                                 "workers": workers, "samples_per_s": rate,
                                 "ratio_to_single_env": rate / reference,
                                 "raw_steps_per_s": raw})
                    print(f"{repeat:>6}{stepping:>9}{num_envs:>6}{workers:>9}{rate:>11.0f}"
                          f"{rate / reference:>10.2f}{raw:>13.0f}")
    scaling = scaling_table(rows, min(args.workers))
    print(f"scaling against {min(args.workers)} worker(s), medians of {args.repeats} repeats: "
          "ours, raw physics, ours / raw")
    for s in scaling:
        print(f"{s['stepping']:>9}{s['envs']:>6}{s['workers']:>9}   {s['ours_x']:.2f}x  "
              f"{s['raw_x']:.2f}x  {s['of_machine']:.2f}")
    os.makedirs(os.path.dirname(args.out), exist_ok=True)
    with open(args.out, "w") as f:
        json.dump({"machine": machine, "task": args.task, "single_env_samples_per_s": reference,
                   "rows": rows, "scaling": scaling, **extra}, f, indent=2)


if __name__ == "__main__":
    main()
