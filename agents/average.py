"""Average the weights of neighbouring checkpoints of one run (a "model soup").

    python -m agents.average runs/s13 --checkpoints 10900 10925 10950 10975 11000 \
        --out runs/s13_avg
    python -m agents.select runs/s13_avg --checkpoints 11000 ...   # then as any run

Neighbouring checkpoints trade held-out successes while their weights stay close; their mean
(Izmailov et al. 2018, stochastic weight averaging) averages that drift out. Saved as
`OUT/model_<newest iteration>.pt` with the newest's infos and no optimiser: any tool takes it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
from collections.abc import Sequence

import torch

from agents.checkpoints import (
    MODEL_KEYS,
    atomic_torch_save,
    models_without_optimiser,
    run_checkpoints,
)
from agents.policy import RUN_SUMMARY

NORMALISER_STD = "obs_normalizer._std"
"""Normaliser buffer derived from the averaged variance (`..._var`), not averaged itself."""


def average_state_dicts(states: Sequence[dict[str, torch.Tensor]]) -> dict[str, torch.Tensor]:
    """Element-wise mean of same-shaped state dicts; integer buffers (sample counts) are the
    largest, and a normaliser's std is the square root of its mean variance."""
    if not states:
        raise ValueError("need at least one state dict to average")
    keys = list(states[0])
    for i, state in enumerate(states[1:], start=1):
        if list(state) != keys:
            raise ValueError(f"state dict {i} has other keys than state dict 0: "
                             f"{sorted(set(state) ^ set(keys))}")
        shapes = [k for k in keys if state[k].shape != states[0][k].shape]
        if shapes:
            raise ValueError(f"state dict {i} has other shapes than state dict 0 for {shapes}")
    out = {}
    for key in keys:
        stacked = torch.stack([state[key] for state in states])
        out[key] = stacked.mean(dim=0) if stacked.is_floating_point() else stacked.max(dim=0).values
    for key in keys:
        if key.endswith(NORMALISER_STD):
            out[key] = torch.sqrt(out[key.removesuffix("_std") + "_var"])
    return out


def average_checkpoints(checkpoints: Sequence[dict]) -> dict:
    """The newest (last) checkpoint less its optimiser, with the models' averaged weights."""
    if not checkpoints:
        raise ValueError("need at least one checkpoint to average")
    slim = [models_without_optimiser(c, f"checkpoint {i}") for i, c in enumerate(checkpoints)]
    averaged = slim[-1]
    for key in MODEL_KEYS:
        averaged[key] = average_state_dicts([c[key] for c in checkpoints])
    return averaged


def average_run(run_dir: str, iterations: Sequence[int], out_dir: str) -> str:
    """Averages `run_dir`'s `model_<it>.pt` for `iterations` into `out_dir` (with the run's
    summary.json, for `agents.ship`); returns the written path."""
    available = run_checkpoints(run_dir)
    missing = [it for it in iterations if it not in available]
    if missing:
        raise ValueError(f"{run_dir} has no checkpoints {missing}; it has "
                         f"{list(available)}")
    if len(set(iterations)) != len(iterations):
        raise ValueError(f"iterations must be distinct, got {list(iterations)}")
    ordered = sorted(iterations)
    checkpoints = [torch.load(available[it], map_location="cpu", weights_only=False)
                   for it in ordered]
    averaged = average_checkpoints(checkpoints)
    averaged["infos"] = {**(averaged.get("infos") or {}), "averaged_iterations": ordered}
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"model_{ordered[-1]}.pt")
    atomic_torch_save(averaged, path)
    summary = os.path.join(run_dir, RUN_SUMMARY)
    if os.path.exists(summary) and os.path.abspath(run_dir) != os.path.abspath(out_dir):
        shutil.copy2(summary, os.path.join(out_dir, RUN_SUMMARY))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir")
    parser.add_argument("--checkpoints", type=int, nargs="+", required=True,
                        help="iterations of the run's model_<it>.pt to average")
    parser.add_argument("--out", required=True, help="folder for the averaged model_<it>.pt")
    args = parser.parse_args()
    path = average_run(args.run_dir, args.checkpoints, args.out)
    print(json.dumps({"averaged": sorted(args.checkpoints), "out": path}))


if __name__ == "__main__":
    main()
