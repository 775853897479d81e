"""What a benchmark steps: random actions, or a trained policy (the training workload), and the
task's config overrides; shared by `benchmarks.throughput` and `benchmarks.batched`."""

from __future__ import annotations

import argparse
import json


def add_workload_arguments(parser: argparse.ArgumentParser) -> None:
    """Adds --policy and --task-kwargs."""
    parser.add_argument("--policy", default=None,
                        help="drive the robots with this policy (agents.policy.load) instead of "
                             "random actions (one that takes the rear heightmap gets it)")
    parser.add_argument("--task-kwargs", default="{}",
                        help="task config overrides as JSON (as agents.train's), e.g. the "
                             "training recipe's: the clearance reward, thrown cubes")


def workload_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace
                       ) -> tuple[object | None, dict]:
    """(policy or None, task kwargs) from the parsed arguments; bad input ends in parser.error.

    A policy that takes the rear heightmap turns it on in the task, so that the envs observe
    what the policy reads.
    """
    try:
        task_kwargs = json.loads(args.task_kwargs)
    except json.JSONDecodeError as error:
        parser.error(f"--task-kwargs is not JSON: {error}")
    if not isinstance(task_kwargs, dict):
        parser.error("--task-kwargs must be a JSON object")
    if args.policy is None:
        return None, task_kwargs
    from agents.policy import load

    try:
        policy = load(args.policy)
    except (OSError, ValueError) as error:
        parser.error(f"--policy: {error}")
    if policy.observes_rear_heightmap:
        task_kwargs.setdefault("rear_heightmap", policy.rear_heightmap)
    return policy, task_kwargs
