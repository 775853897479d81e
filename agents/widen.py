"""Give a trained checkpoint new observation inputs that it starts out ignoring.

    python -m agents.widen agents/pretrained/trot/checkpoint.pt runs/rear/model_7250.pt
    python -m agents.train --resume --log-dir runs/rear --task curriculum_trot \
        --task-kwargs '{"rear_heightmap": true, ...}'   # fine-tune with the rear heightmap

The actor's and the critic's first layers get zero weights for `count` new inputs inserted
at `insert_at` of their (encoded) input, and their observation normalisers the given mean
and std there, so the widened policy acts exactly as before until training finds a use for
the inputs. The default inserts the rear heightmap (`LocomotionConfig.rear_heightmap`): its
64 readings follow the 76 proprioceptive floats once the front heightmap is encoded
(`agents.models`), and the saved run config's task gets `rear_heightmap` (`--task-kwargs`),
so `agents.export` and `--resume` build envs that observe it. The optimiser state, shaped for
the old inputs, is dropped (training resumes with a fresh Adam, as from a shipped checkpoint).
"""

from __future__ import annotations

import argparse
import copy
import json
import os

import torch

from agents.observation_groups import POLICY_HEIGHTMAP_START
from loco_suite.walkers.heightmap import REAR_RAY_GRID

MODEL_KEYS = ("actor_state_dict", "critic_state_dict")
NOMINAL_READING_M = 0.27
"""Flat ground at the nominal standing height: the new readings' normaliser mean."""
READING_STD_M = 0.03
"""The new readings' normaliser std (m): their spread over the training terrains is a few cm,
and a normaliser that has counted millions of samples moves its statistics only slowly."""


def widen_state_dict(state: dict[str, torch.Tensor], insert_at: int, count: int, mean: float,
                     std: float) -> dict[str, torch.Tensor]:
    """One model's state dict with `count` inputs inserted at `insert_at` (see module doc)."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    if not std > 0:
        raise ValueError(f"std must be > 0, got {std}")
    weight = state["mlp.0.weight"]
    if not 0 <= insert_at <= weight.shape[1]:
        raise ValueError(f"insert_at must be in [0, {weight.shape[1]}], got {insert_at}")
    out = dict(state)

    def insert(tensor: torch.Tensor, value: float) -> torch.Tensor:
        shape = (*tensor.shape[:-1], count)
        new = torch.full(shape, value, dtype=tensor.dtype)
        return torch.cat([tensor[..., :insert_at], new, tensor[..., insert_at:]], dim=-1)

    out["mlp.0.weight"] = insert(weight, 0.0)
    if "obs_normalizer._mean" in state:
        out["obs_normalizer._mean"] = insert(state["obs_normalizer._mean"], mean)
        out["obs_normalizer._var"] = insert(state["obs_normalizer._var"], std**2)
        out["obs_normalizer._std"] = insert(state["obs_normalizer._std"], std)
    return out


REAR_TASK_KWARGS = {"rear_heightmap": True}


def widen_checkpoint(checkpoint: dict, insert_at: int = POLICY_HEIGHTMAP_START,
                     count: int = REAR_RAY_GRID.num_rays, mean: float = NOMINAL_READING_M,
                     std: float = READING_STD_M,
                     task_kwargs: dict | None = REAR_TASK_KWARGS) -> dict:
    """An rsl-rl checkpoint whose actor and critic take `count` more inputs (module doc);
    `task_kwargs` are merged into its saved run config's (an agents.train checkpoint's)."""
    missing = [key for key in MODEL_KEYS if key not in checkpoint]
    if missing:
        raise ValueError(f"not an rsl-rl actor-critic checkpoint: no {missing}")
    run_config = checkpoint.get("infos", {}).get("run_config")
    saved = (run_config or {}).get("task_kwargs") or {}
    already = [key for key, value in (task_kwargs or {}).items() if value and saved.get(key)]
    if already:
        raise ValueError(f"the checkpoint's run config already has {already} set: its policy "
                         f"takes those inputs already")
    widened = {key: value for key, value in checkpoint.items()
               if key != "optimizer_state_dict"}
    for key in MODEL_KEYS:
        widened[key] = widen_state_dict(checkpoint[key], insert_at, count, mean, std)
    if task_kwargs and run_config is not None:
        widened["infos"] = copy.deepcopy(checkpoint["infos"])
        config = widened["infos"]["run_config"]
        config["task_kwargs"] = {**(config.get("task_kwargs") or {}), **task_kwargs}
    return widened


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint")
    parser.add_argument("out", help="where to write it, e.g. <log dir>/model_<iteration>.pt")
    parser.add_argument("--insert-at", type=int, default=POLICY_HEIGHTMAP_START)
    parser.add_argument("--count", type=int, default=REAR_RAY_GRID.num_rays)
    parser.add_argument("--mean", type=float, default=NOMINAL_READING_M)
    parser.add_argument("--std", type=float, default=READING_STD_M)
    parser.add_argument("--task-kwargs", type=json.loads, default=REAR_TASK_KWARGS,
                        help="merged into the saved run config's task_kwargs (JSON)")
    args = parser.parse_args()
    if os.path.exists(args.out):
        parser.error(f"{args.out} exists; not overwriting a checkpoint")
    checkpoint = torch.load(args.checkpoint, map_location="cpu", weights_only=False)
    try:
        widened = widen_checkpoint(checkpoint, args.insert_at, args.count, args.mean, args.std,
                                   args.task_kwargs)
    except (ValueError, KeyError) as error:
        parser.error(str(error))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.save(widened, args.out)
    print(f"wrote {args.out}: {args.count} inputs at {args.insert_at}, weights zero")


if __name__ == "__main__":
    main()
