"""Give a trained checkpoint new observation inputs that it starts out ignoring.

    python -m agents.widen agents/pretrained/trot/checkpoint.pt runs/rear/model_7250.pt
    python -m agents.widen runs/trot/stage10/model_9000.pt runs/trot/stage12/model_9000.pt \
        --rear-grid body                               # the rear grid carried under the trunk
    python -m agents.train --resume --log-dir runs/rear --task curriculum_trot \
        --task-kwargs '{"rear_heightmap": true, ...}'   # fine-tune with the rear heightmap

The first layers get zero weights for `count` new inputs at `insert_at`, so the widened policy
acts exactly as before; by default the 64 rear heightmap readings after the 76 proprioceptive
floats, with `rear_heightmap` in the saved task config. The optimiser state is dropped.
"""

from __future__ import annotations

import argparse
import copy
import json
import os

import numpy as np
import torch

from agents.checkpoints import MODEL_KEYS, models_without_optimiser
from agents.observation_groups import POLICY_HEIGHTMAP_START
from loco_suite.walkers.ray_grid import (
    REAR_RAY_GRID,
    REAR_RAY_GRIDS,
    RayGridConfig,
    grid_points_local,
)

NOMINAL_READING_M = 0.27
"""Flat ground at the nominal standing height: the new readings' normaliser mean."""
READING_STD_M = 0.03
"""The new readings' normaliser std (m): their spread over the training terrains."""


def widen_state_dict(state: dict[str, torch.Tensor], insert_at: int, count: int, mean: float,
                     std: float) -> dict[str, torch.Tensor]:
    """One model's state dict with `count` inputs inserted at `insert_at` (see module doc)."""
    if count < 1:
        raise ValueError(f"count must be >= 1, got {count}")
    width = state["mlp.0.weight"].shape[1]
    if not 0 <= insert_at <= width:
        raise ValueError(f"insert_at must be in [0, {width}], got {insert_at}")
    return widen_state_dict_at(state, np.arange(insert_at, insert_at + count), mean, std)


def widen_state_dict_at(state: dict[str, torch.Tensor], new_positions: np.ndarray, mean: float,
                        std: float) -> dict[str, torch.Tensor]:
    """One model's state dict with new inputs at the sorted `new_positions` of the wider input."""
    if not std > 0:
        raise ValueError(f"std must be > 0, got {std}")
    weight = state["mlp.0.weight"]
    positions = np.asarray(new_positions, np.int64)
    width = weight.shape[1] + positions.size
    if (positions.size == 0 or np.any(np.diff(positions) <= 0) or positions[0] < 0
            or positions[-1] >= width):
        raise ValueError(f"new_positions must be distinct, sorted and in [0, {width}), "
                         f"got {positions.tolist()}")
    old = torch.as_tensor(np.setdiff1d(np.arange(width), positions))
    out = dict(state)

    def insert(tensor: torch.Tensor, value: float) -> torch.Tensor:
        new = torch.full((*tensor.shape[:-1], width), value, dtype=tensor.dtype)
        new[..., old] = tensor
        return new

    out["mlp.0.weight"] = insert(weight, 0.0)
    if "obs_normalizer._mean" in state:
        out["obs_normalizer._mean"] = insert(state["obs_normalizer._mean"], mean)
        out["obs_normalizer._var"] = insert(state["obs_normalizer._var"], std**2)
        out["obs_normalizer._std"] = insert(state["obs_normalizer._std"], std)
    return out


REAR_TASK_KWARGS = {"rear_heightmap": True}
WIDER_REAR_GRIDS = tuple(name for name, grid in REAR_RAY_GRIDS.items() if grid != REAR_RAY_GRID)
"""The `REAR_RAY_GRIDS` a `rear_heightmap=True` checkpoint can be carried over to."""


def widen_checkpoint(checkpoint: dict, insert_at: int = POLICY_HEIGHTMAP_START,
                     count: int = REAR_RAY_GRID.num_rays, mean: float = NOMINAL_READING_M,
                     std: float = READING_STD_M,
                     task_kwargs: dict | None = REAR_TASK_KWARGS) -> dict:
    """An rsl-rl checkpoint whose actor and critic take `count` more inputs (module doc);
    `task_kwargs` are merged into its saved run config's (an agents.train checkpoint's)."""
    widened = models_without_optimiser(checkpoint)
    run_config = checkpoint.get("infos", {}).get("run_config")
    saved = (run_config or {}).get("task_kwargs") or {}
    already = [key for key, value in (task_kwargs or {}).items() if value and saved.get(key)]
    if already:
        raise ValueError(f"the checkpoint's run config already has {already} set: its policy "
                         f"takes those inputs already")
    for key in MODEL_KEYS:
        widened[key] = widen_state_dict(checkpoint[key], insert_at, count, mean, std)
    if task_kwargs and run_config is not None:
        widened["infos"] = copy.deepcopy(checkpoint["infos"])
        config = widened["infos"]["run_config"]
        config["task_kwargs"] = {**(config.get("task_kwargs") or {}), **task_kwargs}
    return widened


def grid_new_positions(old: RayGridConfig, new: RayGridConfig) -> np.ndarray:
    """Indices, in `new`'s reading order, of the grid points `old` lacks; `old`'s points must
    all be `new`'s, in the same order."""
    old_points = np.round(grid_points_local(old), 6)
    new_points = np.round(grid_points_local(new), 6)
    matches = [np.flatnonzero((new_points == point).all(axis=1)) for point in old_points]
    if any(m.size != 1 for m in matches):
        raise ValueError("the old grid's points are not all points of the new grid")
    kept = np.array([m[0] for m in matches])
    if np.any(np.diff(kept) <= 0):
        raise ValueError("the old grid's points come in another order in the new grid")
    return np.setdiff1d(np.arange(new.num_rays), kept)


def widen_rear_grid(checkpoint: dict, grid_name: str, mean: float = NOMINAL_READING_M,
                    std: float = READING_STD_M) -> dict:
    """A `rear_heightmap=True` checkpoint carried over to the larger rear grid `grid_name`
    (e.g. "body"), the new cells' weights zero."""
    if grid_name not in WIDER_REAR_GRIDS:
        raise ValueError(f"grid_name must be one of {list(WIDER_REAR_GRIDS)}, got {grid_name!r}")
    widened = models_without_optimiser(checkpoint)
    run_config = checkpoint.get("infos", {}).get("run_config")
    saved = (run_config or {}).get("task_kwargs") or {}
    if run_config is not None and saved.get("rear_heightmap") is not True:
        raise ValueError(f"the checkpoint was trained with rear_heightmap="
                         f"{saved.get('rear_heightmap', False)!r}; widen one trained with True")
    positions = POLICY_HEIGHTMAP_START + grid_new_positions(REAR_RAY_GRID,
                                                            REAR_RAY_GRIDS[grid_name])
    for key in MODEL_KEYS:
        widened[key] = widen_state_dict_at(checkpoint[key], positions, mean, std)
    if run_config is not None:
        widened["infos"] = copy.deepcopy(checkpoint["infos"])
        widened["infos"]["run_config"]["task_kwargs"]["rear_heightmap"] = grid_name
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
    parser.add_argument("--rear-grid", choices=WIDER_REAR_GRIDS,
                        help="instead: carry a rear_heightmap=True checkpoint over to this "
                             "larger rear grid (--insert-at, --count, --task-kwargs unused)")
    args = parser.parse_args()
    if os.path.exists(args.out):
        parser.error(f"{args.out} exists; not overwriting a checkpoint")
    checkpoint = torch.load(args.checkpoint, map_location="cpu", weights_only=False)
    try:
        if args.rear_grid:
            widened = widen_rear_grid(checkpoint, args.rear_grid, args.mean, args.std)
            what = f"the rear grid carried over to {args.rear_grid!r}, new cells' weights zero"
        else:
            widened = widen_checkpoint(checkpoint, args.insert_at, args.count, args.mean,
                                       args.std, args.task_kwargs)
            what = f"{args.count} inputs at {args.insert_at}, weights zero"
    except (ValueError, KeyError) as error:
        parser.error(str(error))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    torch.save(widened, args.out)
    print(f"wrote {args.out}: {what}")


if __name__ == "__main__":
    main()
