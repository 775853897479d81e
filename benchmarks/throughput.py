"""Environment control steps/s per task against raw `mj_step` of the identical model.

    python -m benchmarks.throughput [--tasks flat_trot stairs_trot] [--steps 2000]
    python -m benchmarks.throughput --policy agents/pretrained/trot   # trotting workload
    python -m benchmarks.throughput --batch 32 --policy agents/pretrained/trot  # as training
    python -m benchmarks.throughput --batch 32 --policy agents/pretrained/trot \
        --tasks curriculum_trot --task-kwargs "$(cat kwargs.json)"  # the recipe's task config

Each of the environment's control steps is replayed at once with raw `mujoco.mj_step(model,
data, n_substeps)` on the same compiled model from the same state with the same controls: the
physics limit for exactly the states the environment visits (interleaved, so the VM's
varying speed slows both alike). The ratio
ours/raw is the share of time spent in physics (1.0 = no overhead). Random actions make the
robot fall (cheap physics, frequent resets); `--policy` drives it with a trained policy
instead, the training workload (the policy's own time is not counted). The replay also
times the 192-ray heightmap scan alone (the env's own `BatchRayCaster`, N = 1) at every
visited state ("rays us"): part of the environment's overhead over raw physics. `--batch N`
steps N envs as one `LocomotionBatch` (how a training worker steps its share) and replays
each env's steps the same way; "env steps/s" then counts the steps of all N, and "rays us" is
the batch's own scan (`BatchRayCaster`, all N fans at once) per env-step. `--task-kwargs`
sets the task config as `agents.train` does (the training recipe adds the clearance reward's
terrain queries, thrown cubes and the curriculum's courses). `--no-mujoco-timer` switches off
the clock that MuJoCo 4.2's bindings install, as the training workers do: the physics is then
faster and the same overhead a larger share. Prints a table and writes JSON to
benchmarks/results/throughput[_policy][_batch].json.
"""

from __future__ import annotations

import argparse
import os
import time

import mujoco
import numpy as np

import loco_suite
from benchmarks import write_results
from benchmarks.workload import add_workload_arguments, workload_from_args
from loco_suite.provenance import describe_machine
from loco_suite.simulation.physics_stepping import disable_mujoco_timer
from loco_suite.tasks.observation_layout import POLICY_OBSERVATION, flatten
from loco_suite.walkers.batch_scan import BatchRayCaster
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

_STATE = mujoco.mjtState.mjSTATE_INTEGRATION


class StateBeforePhysics:
    """Keeps an env's MuJoCo state from right before each of its physics calls (after the
    task's controls and any cube it throws), for the raw replay; the seconds spent copying
    it are kept apart (`seconds`), to be taken off the environment's time."""

    def __init__(self, env) -> None:
        runner = env.task.substep_runner
        model, data = env.physics.model.ptr, env.physics.data.ptr
        self.state = np.empty(mujoco.mj_stateSize(model, _STATE))
        self.seconds = 0.0
        advance = runner.advance

        def recorded_step() -> bool:
            t0 = time.perf_counter()
            mujoco.mj_getState(model, data, self.state, _STATE)
            self.seconds += time.perf_counter() - t0
            return advance()

        runner.advance = recorded_step  # the instance's: what the env and the batch call


def measure(task: str, steps: int, seed: int = 0, policy=None,
            task_kwargs: dict | None = None) -> dict[str, float]:
    """Times `steps` control steps of ('a1', task) against the raw physics (`measure_env`)."""
    env = loco_suite.load("a1", task, seed=seed, **(task_kwargs or {}))
    return measure_env(env, steps, seed=seed, policy=policy)


def measure_env(env, steps: int, seed: int = 0, policy=None) -> dict[str, float]:
    """Times `steps` control steps of a loco_suite environment against the raw physics,
    interleaved.

    After each environment step, the step is replayed from the state right before its physics
    (`StateBeforePhysics`: after the controls and any cube thrown) with raw
    `mj_step` on a twin MjData with the same controls (the same trajectory, checked), so the
    same contacts and solver work with nothing else around it, and a busy machine slows both
    sides alike. The heightmap scan alone is timed at each replayed state too.
    Actions are uniform random, or `policy(observation)` when a policy is given.
    """
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    random_actions = rng.uniform(spec.minimum, spec.maximum, size=(steps, *spec.shape))
    env.reset()  # composer compiles the physics again at the first reset
    model, data = env.physics.model.ptr, env.physics.data.ptr
    n_substeps = env.task.timing.n_substeps
    before = StateBeforePhysics(env)
    twin = mujoco.MjData(model)
    walker = env.task.walker
    env_s = raw_s = rays_s = reset_s = 0.0
    same, episodes = True, 1
    t0 = time.perf_counter()
    timestep = env.reset()
    reset_s += time.perf_counter() - t0
    rays = BatchRayCaster([walker.scanner], [model], [data])  # the env's own caster, N = 1
    geom_id = np.zeros((1, walker.scanner.config.num_rays), np.int32)
    dist = np.zeros(geom_id.shape)
    for random_action in random_actions:
        action = random_action if policy is None else policy(timestep.observation)
        t0, copy_s = time.perf_counter(), before.seconds
        timestep = env.step(action)
        env_s += time.perf_counter() - t0 - (before.seconds - copy_s)
        mujoco.mj_setState(model, twin, before.state, _STATE)
        twin.ctrl[:] = data.ctrl
        t0 = time.perf_counter()
        mujoco.mj_step(model, twin, n_substeps)
        raw_s += time.perf_counter() - t0
        same = same and bool(np.allclose(twin.qpos, data.qpos))
        base_pos = walker.base_position(env.physics)[None]
        yaw = walker.base_roll_pitch_yaw(env.physics)[2:]
        t0 = time.perf_counter()
        rays.cast(base_pos, yaw, np.ones(1, bool), geom_id, dist)
        rays_s += time.perf_counter() - t0
        if timestep.last():
            t0 = time.perf_counter()
            timestep = env.reset()
            reset_s += time.perf_counter() - t0
            rays.reset(0)
            episodes += 1
    return {
        "env_steps_per_s": steps / env_s,
        "raw_steps_per_s": steps / raw_s,
        "ratio": raw_s / env_s,
        "rays_us_per_step": 1e6 * rays_s / steps,
        "reset_ms": 1e3 * reset_s / episodes,
        "episodes": episodes,
        "same_trajectory": same,
    }


def measure_batch(task: str, steps: int, num_envs: int, seed: int = 0, policy=None,
                  task_kwargs: dict | None = None) -> dict[str, float]:
    """`measure` for `num_envs` envs stepped as one `LocomotionBatch` (`steps` in all).

    The raw replay is interleaved: after each batch step, every env's step is replayed from
    its state right before its physics (`StateBeforePhysics`: thrown cubes included) on a
    twin MjData with the same controls, so a busy machine slows both sides alike (this VM's
    speed varies by up to 1.5x within a minute).
    """
    batch = LocomotionBatch([loco_suite.load("a1", task, seed=seed + i, **(task_kwargs or {}))
                             for i in range(num_envs)])
    envs = batch.envs
    spec = envs[0].action_spec()
    rng = np.random.default_rng(seed)
    handles = [(env.physics.model.ptr, env.physics.data.ptr) for env in envs]
    twins = [mujoco.MjData(model) for model, _ in handles]
    before = [StateBeforePhysics(env) for env in envs]
    n_substeps = envs[0].task.timing.n_substeps
    rays = BatchRayCaster([env.task.walker.scanner for env in envs],
                          [model for model, _ in handles], [data for _, data in handles])
    base_pos, yaw = np.zeros((num_envs, 3)), np.zeros(num_envs)
    num_rays = envs[0].task.walker.scanner.config.num_rays
    geom_id, dist = np.zeros((num_envs, num_rays), np.int32), np.zeros((num_envs, num_rays))
    batch_s = raw_s = rays_s = reset_s = 0.0
    same, resets, batch_steps = True, 0, max(steps // num_envs, 1)
    for _ in range(batch_steps):
        if policy is None:
            actions = rng.uniform(spec.minimum, spec.maximum, size=(num_envs, *spec.shape))
        else:
            actions = policy.vectors(flatten(batch.observation, POLICY_OBSERVATION))
        copy_s = sum(b.seconds for b in before)
        t0 = time.perf_counter()
        result = batch.step(actions)
        batch_s += time.perf_counter() - t0 - (sum(b.seconds for b in before) - copy_s)
        for i, ((model, data), twin) in enumerate(zip(handles, twins, strict=True)):
            mujoco.mj_setState(model, twin, before[i].state, _STATE)
            twin.ctrl[:] = data.ctrl
            t0 = time.perf_counter()
            mujoco.mj_step(model, twin, n_substeps)
            raw_s += time.perf_counter() - t0
            same = same and bool(np.allclose(twin.qpos, data.qpos))
            walker, physics = envs[i].task.walker, envs[i].physics
            base_pos[i] = walker.base_position(physics)
            yaw[i] = walker.base_roll_pitch_yaw(physics)[2]
        t0 = time.perf_counter()
        rays.cast(base_pos, yaw, np.ones(num_envs, bool), geom_id, dist)
        rays_s += time.perf_counter() - t0
        for i in np.flatnonzero(result.last):
            t0 = time.perf_counter()
            batch.reset(int(i))
            reset_s += time.perf_counter() - t0
            rays.reset(int(i))
            resets += 1
    total = batch_steps * num_envs
    return {
        "env_steps_per_s": total / batch_s,
        "raw_steps_per_s": total / raw_s,
        "ratio": raw_s / batch_s,
        "rays_us_per_step": 1e6 * rays_s / total,
        "reset_ms": 1e3 * reset_s / max(resets, 1),
        "episodes": num_envs + resets,
        "same_trajectory": same,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    default_tasks = [t for r, t in loco_suite.ALL_TASKS if t.endswith("_trot")] or ["flat_stand"]
    parser.add_argument("--tasks", nargs="+", default=default_tasks)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=0,
                        help="step this many envs as one LocomotionBatch (0: one env alone)")
    add_workload_arguments(parser)
    parser.add_argument("--no-mujoco-timer", action="store_true",
                        help="switch off MuJoCo's per-stage clock first, for both sides, as the "
                             "training workers do (physics_stepping.disable_mujoco_timer)")
    parser.add_argument("--out", default=None,
                        help="JSON output (default benchmarks/results/"
                             "throughput[_policy][_batch].json)")
    args = parser.parse_args()
    policy, task_kwargs = workload_from_args(parser, args)
    if args.no_mujoco_timer and not disable_mujoco_timer():
        parser.error("MuJoCo's library was not found beside its bindings: the clock stays on")
    name = "throughput" + ("" if policy is None else "_policy") + ("_batch" if args.batch else "")
    out = args.out or os.path.join("benchmarks", "results", f"{name}.json")
    machine = describe_machine()
    actions = "random actions" if policy is None else f"policy {args.policy}"
    stepping = f"a LocomotionBatch of {args.batch} envs" if args.batch else "one env"
    clock = "; MuJoCo's clock off" if args.no_mujoco_timer else ""
    print(f"machine: {machine}; one process, {stepping}, {actions}, {args.steps} control "
          f"steps{clock}")
    print(f"{'task':<18}{'env steps/s':>12}{'raw steps/s':>12}{'ratio':>8}{'reset ms':>10}"
          f"{'rays us':>9}{'episodes':>9}{'same':>6}")
    results = {}
    for task in args.tasks:
        row = (measure_batch(task, args.steps, args.batch, policy=policy, task_kwargs=task_kwargs)
               if args.batch else measure(task, args.steps, policy=policy, task_kwargs=task_kwargs))
        results[task] = row
        print(f"{task:<18}{row['env_steps_per_s']:>12.0f}{row['raw_steps_per_s']:>12.0f}"
              f"{row['ratio']:>8.2f}{row['reset_ms']:>10.2f}{row['rays_us_per_step']:>9.0f}"
              f"{row['episodes']:>9}"
              f"{'yes' if row['same_trajectory'] else 'NO':>6}")
    write_results(out, machine, steps=args.steps, actions=actions, batch=args.batch,
                  task_kwargs=task_kwargs, mujoco_timer=not args.no_mujoco_timer,
                  results=results)


if __name__ == "__main__":
    main()
