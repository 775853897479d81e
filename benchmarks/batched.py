"""Batched-env throughput: samples/s against sub-envs and workers, reset cost, memory.

    python -m benchmarks.batched [--task flat_trot] [--envs 8 32 128] [--workers 1 2]
                                 [--stepping batched alone] [--repeats 3]
                                 [--worker-spin-s 0 0.005]
    python -m benchmarks.batched --task curriculum_trot --policy agents/pretrained/trot \
        --task-kwargs "$K"   # the training workload; K: the policy's manifest's task_kwargs

For each (N sub-envs, W workers, stepping) it steps `BatchedEnv` with random actions (or a
policy's, computed in this process and not counted: `--policy`) and the training's
observation groups for a fixed time, and reports samples/s of `BatchedEnv.step` next to one
in-process environment stepped alone (the 1-core reference), so the ratios are measured in
one run; "loop /s" counts the actions' computation too (what the polling workers of
`--worker-spin-s` could slow; several values alternate every few steps of one env). Random
actions make the robots fall within ~100 steps: cheap physics, a reset every few batch steps;
a trotting policy gives the training's long episodes and full contacts.
The workers' scaling (W workers against the fewest) is set beside the machine's own for the
same physics: the sub-envs' states right before each physics call are recorded once, and W
processes replay their shares of them with raw `mj_step` (`raw_physics_rate`), no Python task,
observation or exchange. Each repeat measures every configuration and its raw replay back to
back, so the VM's drifting speed (up to 1.5x within minutes here) slows both alike; the table
gives the medians of the repeats' ratios. Memory per sub-env is the growth of the resident
set of one process building 16 environments. Writes benchmarks/results/batched.json.
"""

from __future__ import annotations

import argparse
import itertools
import multiprocessing
import os
import resource
import time
from collections.abc import Sequence

import mujoco
import numpy as np

import loco_suite
from agents import observation_groups
from benchmarks import write_results
from benchmarks.throughput import StateBeforePhysics
from benchmarks.workload import add_workload_arguments, workload_from_args
from loco_suite.provenance import describe_machine
from loco_suite.simulation.physics_stepping import disable_mujoco_timer
from loco_suite.tasks.observation_layout import POLICY_OBSERVATION, flatten
from loco_suite.wrappers.batched import WORKER_SPIN_S, BatchedEnv, TaskFactory
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

SPIN_BLOCK_STEPS = 10
"""Steps of one `worker_spin_s` before the next is tried (`batched_rate`)."""
RANDOM_ACTION_SCALE = 0.3
"""Random actions are uniform over this fraction of the action range (the robots stay up
longer than with the full range)."""


def single_env_rate(task: str, seconds: float, policy=None, task_kwargs: dict | None = None
                    ) -> float:
    """Control steps/s of one environment in this process (steps and resets counted, the
    policy's own time not)."""
    env = loco_suite.load("a1", task, seed=0, **(task_kwargs or {}))
    timestep = env.reset()
    spec = env.action_spec()
    rng = np.random.default_rng(0)
    steps, stepping_s, start = 0, 0.0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        action = (rng.uniform(spec.minimum, spec.maximum) * RANDOM_ACTION_SCALE
                  if policy is None else policy(timestep.observation))
        t0 = time.perf_counter()
        timestep = env.step(action)
        if timestep.last():
            timestep = env.reset()
        stepping_s += time.perf_counter() - t0
        steps += 1
    return steps / stepping_s


def _batch_actions(policy, observations: np.ndarray, rng: np.random.Generator,
                   low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Actions (n, A): the policy's for the "policy" vectors (n, D), else uniform random."""
    if policy is None:
        return rng.uniform(low, high, (len(observations), low.size)) * RANDOM_ACTION_SCALE
    return policy.vectors(observations)


def batched_rate(task: str, num_envs: int, workers: int, seconds: float, stepping: str,
                 policy=None, task_kwargs: dict | None = None,
                 worker_spins_s: Sequence[float] = (WORKER_SPIN_S,)
                 ) -> dict[float, tuple[float, float]]:
    """Per `worker_spin_s`: samples/s of `BatchedEnv.step` with the training's observation
    groups, and of the whole loop (the actions' computation in this process included).
    "batched" steps each worker's share as one `LocomotionBatch`, "alone" each sub-env by
    itself. Several spins alternate every `SPIN_BLOCK_STEPS` steps of one env, so the VM's
    drifting speed slows them alike."""
    steps = dict.fromkeys(worker_spins_s, 0)
    stepping_s, loop_s = dict.fromkeys(worker_spins_s, 0.0), dict.fromkeys(worker_spins_s, 0.0)
    with BatchedEnv(TaskFactory("a1", task, task_kwargs or {}), num_envs, seed=0,
                    num_workers=workers, observation_fn=observation_groups.policy_and_privileged,
                    info_fn=observation_groups.step_log,
                    locomotion_batch=stepping == "batched") as env:
        rng = np.random.default_rng(0)
        low, high = env.action_low, env.action_high
        observations = env.step(_batch_actions(policy, env.observations["policy"], rng,
                                               low, high))[0]  # warm up
        start = time.perf_counter()
        for block in itertools.count():
            if time.perf_counter() - start >= seconds * len(worker_spins_s):
                break
            spin_s = worker_spins_s[block % len(worker_spins_s)]
            env.worker_spin_s = spin_s
            block_start = time.perf_counter()
            for _ in range(SPIN_BLOCK_STEPS):
                actions = _batch_actions(policy, observations["policy"], rng, low, high)
                t0 = time.perf_counter()
                observations = env.step(actions)[0]
                stepping_s[spin_s] += time.perf_counter() - t0
            loop_s[spin_s] += time.perf_counter() - block_start
            steps[spin_s] += SPIN_BLOCK_STEPS
    return {spin_s: (steps[spin_s] * num_envs / stepping_s[spin_s],
                     steps[spin_s] * num_envs / loop_s[spin_s]) for spin_s in worker_spins_s}


class RecordedPhysics:
    """The MuJoCo state of each of `num_envs` sub-envs right before each of its physics calls
    (`StateBeforePhysics`; controls included), over `steps` batch steps of the actions
    `batched_rate` takes (sub-env i seeded `seed + i`, as `BatchedEnv` seeds it)."""

    def __init__(self, task: str, num_envs: int, steps: int, seed: int = 0, policy=None,
                 task_kwargs: dict | None = None) -> None:
        batch = LocomotionBatch([loco_suite.load("a1", task, seed=seed + i, **(task_kwargs or {}))
                                 for i in range(num_envs)])
        before = [StateBeforePhysics(env) for env in batch.envs]
        self.models = [env.physics.model.ptr for env in batch.envs]
        self.n_substeps = batch.envs[0].task.timing.n_substeps
        self.states = [np.empty((steps, b.state.size)) for b in before]
        spec = batch.envs[0].action_spec()
        rng = np.random.default_rng(seed)
        for k in range(steps):
            observations = flatten(batch.observation, POLICY_OBSERVATION)
            actions = _batch_actions(policy, observations, rng, spec.minimum, spec.maximum)
            result = batch.step(actions)
            for i, b in enumerate(before):
                self.states[i][k] = b.state
            for i in np.flatnonzero(result.last):
                batch.reset(int(i))


def _replay_share(recorded: RecordedPhysics, share: np.ndarray, seconds: float, barrier,
                  results) -> None:
    """Replays sub-envs `share` of `recorded` with raw `mj_step`, cycling through the steps,
    for `seconds` once every process is ready; puts the control steps per second done."""
    disable_mujoco_timer()  # as in BatchedEnv's workers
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
        key = (row["envs"], row["stepping"], row["worker_spin_s"])
        by_key.setdefault(key, {}).setdefault(row["repeat"], []).append(row)
    table = []
    for (envs, stepping, spin_s), repeats in by_key.items():
        workers = sorted({r["workers"] for rs in repeats.values() for r in rs} - {base_workers})
        for w in workers:
            ours, raw = [], []
            for rs in repeats.values():
                at = {r["workers"]: r for r in rs}
                ours.append(at[w]["samples_per_s"] / at[base_workers]["samples_per_s"])
                raw.append(at[w]["raw_steps_per_s"] / at[base_workers]["raw_steps_per_s"])
            quotient = [o / r for o, r in zip(ours, raw, strict=True)]
            table.append({"envs": envs, "stepping": stepping, "worker_spin_s": spin_s,
                          "workers": w,
                          "base_workers": base_workers, "ours_x": float(np.median(ours)),
                          "raw_x": float(np.median(raw)),
                          "of_machine": float(np.median(quotient))})
    return table


def reset_and_memory(task: str, count: int = 16, task_kwargs: dict | None = None
                     ) -> dict[str, float]:
    before_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    envs = [loco_suite.load("a1", task, seed=i, **(task_kwargs or {})) for i in range(count)]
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
    parser.add_argument("--worker-spin-s", type=float, nargs="+", default=[WORKER_SPIN_S],
                        help="BatchedEnv(worker_spin_s=...) values to compare (s; 0: workers "
                             "block at once between steps)")
    parser.add_argument("--record-steps", type=int, default=100,
                        help="batch steps of recorded physics for the raw replay")
    add_workload_arguments(parser)
    parser.add_argument("--out", default=os.path.join("benchmarks", "results", "batched.json"))
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1 (got {args.repeats})")
    policy, task_kwargs = workload_from_args(parser, args)
    workload = {"policy": policy, "task_kwargs": task_kwargs}
    machine = describe_machine()
    actions = "random actions" if policy is None else f"policy {args.policy}"
    # First: the resident set's peak is still one env's.
    extra = reset_and_memory(args.task, task_kwargs=task_kwargs)
    reference = single_env_rate(args.task, args.seconds, **workload)
    print(f"machine: {machine}; task {args.task}, {actions}; one env in-process: "
          f"{reference:.0f} samples/s")
    print(f"reset {extra['reset_ms']:.2f} ms, memory {extra['memory_mb_per_env']:.1f} MB/env")
    print(f"{'repeat':>6}{'stepping':>9}{'spin ms':>8}{'envs':>6}{'workers':>9}{'samples/s':>11}"
          f"{'vs 1 env':>10}{'loop /s':>9}{'raw steps/s':>13}")
    rows = []
    for num_envs in args.envs:
        recorded = RecordedPhysics(args.task, num_envs, args.record_steps, **workload)
        for repeat in range(args.repeats):
            for stepping, workers in itertools.product(args.stepping, args.workers):
                rates = batched_rate(args.task, num_envs, workers, args.seconds, stepping,
                                     worker_spins_s=args.worker_spin_s, **workload)
                raw = raw_physics_rate(recorded, workers, args.seconds)
                for spin_s, (rate, loop_rate) in rates.items():
                    rows.append({"repeat": repeat, "stepping": stepping,
                                 "worker_spin_s": spin_s, "envs": num_envs, "workers": workers,
                                 "samples_per_s": rate, "loop_samples_per_s": loop_rate,
                                 "ratio_to_single_env": rate / reference,
                                 "raw_steps_per_s": raw})
                    print(f"{repeat:>6}{stepping:>9}{1e3 * spin_s:>8.1f}{num_envs:>6}"
                          f"{workers:>9}{rate:>11.0f}{rate / reference:>10.2f}{loop_rate:>9.0f}"
                          f"{raw:>13.0f}")
    scaling = scaling_table(rows, min(args.workers))
    print(f"scaling against {min(args.workers)} worker(s), medians of {args.repeats} repeats: "
          "ours, raw physics, ours / raw")
    for s in scaling:
        print(f"{s['stepping']:>9}{1e3 * s['worker_spin_s']:>8.1f}{s['envs']:>6}{s['workers']:>9}"
              f"   {s['ours_x']:.2f}x  "
              f"{s['raw_x']:.2f}x  {s['of_machine']:.2f}")
    write_results(args.out, machine, task=args.task, actions=actions, task_kwargs=task_kwargs,
                  single_env_samples_per_s=reference, rows=rows, scaling=scaling, **extra)


if __name__ == "__main__":
    main()
