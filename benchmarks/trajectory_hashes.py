"""Hashes of seeded rollouts, to show that a change moves no bit of what the tasks compute.

    python -m benchmarks.trajectory_hashes OUT.json [--steps 150]
    python -m benchmarks.trajectory_hashes --compare BEFORE.json AFTER.json

Steps every registered task (random joint targets about the stand), the recipes' task configs
(`STAGE17`: thrown cubes, the clearance reward, the under-trunk grid; `STAGE23`: every
randomisation, latencies, the motor envelope, joint margins; `FAST_A`), one `LocomotionBatch`
of three sub-envs of each, and the shipped policies on every terrain (one env and a batch),
and hashes every observation, reward, discount and reward term (SHA-256 of the float64 bytes,
-0.0 read as 0.0). Run it on the code before and after a change, then `--compare`. numpy's
SIMD kernels differ between CPUs in their last bits (exp, arctan2, arcsin with AVX-512); to
compare with the compiled step's libm arithmetic, run both sides with numpy's baseline
kernels: `NPY_DISABLE_CPU_FEATURES="X86_V4 AVX512_ICL"`.
"""

from __future__ import annotations

import argparse
import hashlib
import json

import numpy as np

import loco_suite
from agents.policy import load, trained_task_kwargs
from agents.recipes.shipped import FAST_A, STAGE17, STAGE23
from loco_suite.tasks.observation_layout import POLICY_OBSERVATION, flatten
from loco_suite.wrappers.locomotion_batch import LocomotionBatch

CURRICULUM_ONLY = ("curriculum", "terrain_configs")
"""Task keywords of `curriculum_trot` alone (left out for the other tasks)."""
TERRAIN_TASKS = ("platforms_trot", "hurdles_trot", "stairs_trot", "heightfield_trot",
                 "mixed_trot", "curriculum_trot")


def _add(digest, values) -> None:
    digest.update(np.ascontiguousarray(np.asarray(values, np.float64) + 0.0).tobytes())


def _plain(config: dict) -> dict:
    return json.loads(json.dumps(config))


def _stand(env) -> np.ndarray:
    return env.physics.bind(env.task.walker.observable_joints).qpos.copy()


def single(task: str, kwargs: dict, steps: int, seed: int, policy_path: str | None = None
           ) -> str:
    """One env's rollout: random targets about the stand, or a policy's actions."""
    policy = None if policy_path is None else load(policy_path)
    env = loco_suite.load("a1", task, seed=seed, **kwargs)
    rng, digest = np.random.default_rng(seed), hashlib.sha256()
    timestep = env.reset()
    stand = _stand(env)
    for _ in range(steps):
        action = (stand + rng.normal(0.0, 0.15, 12) if policy is None
                  else policy(timestep.observation))
        timestep = env.step(action)
        for key in sorted(timestep.observation):
            _add(digest, timestep.observation[key])
        _add(digest, [timestep.reward or 0.0,
                      1.0 if timestep.discount is None else timestep.discount])
        if timestep.last():
            timestep = env.reset()
    return digest.hexdigest()[:16]


def batch(task: str, kwargs: dict, steps: int, seed: int, policy_path: str | None = None,
          num_envs: int = 3) -> str:
    """A `LocomotionBatch`'s rollout (observations, rewards, discounts, reward terms)."""
    policy = None if policy_path is None else load(policy_path)
    envs = [loco_suite.load("a1", task, seed=seed + i, **kwargs) for i in range(num_envs)]
    stepper = LocomotionBatch(envs)
    rng, digest, stand = np.random.default_rng(seed), hashlib.sha256(), _stand(envs[0])
    for _ in range(steps):
        actions = (stand + rng.normal(0.0, 0.15, (num_envs, 12)) if policy is None
                   else policy.vectors(flatten(stepper.observation, POLICY_OBSERVATION)))
        result = stepper.step(actions)
        for key in sorted(result.observation):
            _add(digest, result.observation[key])
        _add(digest, result.reward)
        _add(digest, result.discount)
        for key in sorted(result.reward_terms):
            _add(digest, result.reward_terms[key])
        for i in np.flatnonzero(result.last):
            stepper.reset(i)
    return digest.hexdigest()[:16]


def policy_kwargs(policy_path: str, task: str) -> dict:
    kwargs = trained_task_kwargs(policy_path)
    return kwargs if task == "curriculum_trot" else {
        key: value for key, value in kwargs.items() if key not in CURRICULUM_ONLY}


def hashes(steps: int) -> dict[str, str]:
    """Every rollout's hash, by name."""
    out = {task: single(task, {}, steps, 1) for _, task in loco_suite.ALL_TASKS}
    out["curriculum_stage17"] = single("curriculum_trot", _plain(STAGE17), 3 * steps, 2)
    out["curriculum_stage23"] = single("curriculum_trot", _plain(STAGE23), 3 * steps, 3)
    out["curriculum_fast_a"] = single("curriculum_trot", _plain(FAST_A), steps, 4)
    out["batch_stage17"] = batch("curriculum_trot", _plain(STAGE17), 2 * steps, 5)
    out["batch_stage23"] = batch("curriculum_trot", _plain(STAGE23), 2 * steps, 6)
    out["batch_flat"] = batch("flat_trot", {}, steps, 7)
    rear = "agents/pretrained/trot_rear"
    for task in TERRAIN_TASKS:
        out[f"trot_rear_{task}"] = single(task, policy_kwargs(rear, task), 3 * steps, 8, rear)
    trot = "agents/pretrained/trot"
    out["trot_flat_trot"] = single("flat_trot", policy_kwargs(trot, "flat_trot"), 2 * steps, 9,
                                   trot)
    for seed, name in ((10, "trot_rear_dr12"), (11, "trot_rear")):
        path = f"agents/pretrained/{name}"
        out[f"batch_{name}"] = batch("curriculum_trot", policy_kwargs(path, "curriculum_trot"),
                                     2 * steps, seed, path)
    return out


def _read(path: str) -> dict[str, str]:
    with open(path) as f:
        return json.load(f)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", help="JSON file of the hashes")
    parser.add_argument("--steps", type=int, default=150)
    parser.add_argument("--compare", nargs=2, metavar=("BEFORE", "AFTER"))
    args = parser.parse_args()
    if args.compare:
        before, after = (_read(path) for path in args.compare)
        moved = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
        print(f"{len(before)} rollouts; " + (f"moved: {', '.join(moved)}" if moved
                                             else "every hash the same"))
        raise SystemExit(1 if moved else 0)
    if not args.out:
        parser.error("give OUT.json, or --compare BEFORE AFTER")
    result = hashes(args.steps)
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
