"""Export any training checkpoint as a policy, e.g. to evaluate a run while it trains.

    python -m agents.export runs/trot/model_1500.pt --out runs/trot/export_1500
    python -m agents.evaluate all --policy runs/trot/export_1500 --out runs/trot/eval_1500

Rebuilds the run's models from the checkpoint's saved config and writes policy.pt and
policy.onnx (encoder and normaliser inside), checked against the checkpoint's own actions.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import dataclasses
import io
import os
import pickle

import torch

from agents.heightmap_autoencoder import ENCODER_PATH
from agents.train import CheckpointingRunner, export_and_verify, make_env
from agents.train_config import REMOVED_OPTIONS, PPOConfig, TrainConfig

EXPORT_ENVS = 2
"""Sub-envs stepped (in-process) to record the observations the exports are checked on."""


def run_config_of(checkpoint_path: str) -> TrainConfig:
    """The TrainConfig a checkpoint was trained with; unknown fields are dropped, but a
    `REMOVED_OPTIONS` option saved on is refused (this code cannot train that way)."""
    if not os.path.isfile(checkpoint_path):
        raise FileNotFoundError(f"no checkpoint file {checkpoint_path}")
    try:
        saved = torch.load(checkpoint_path, map_location="cpu", weights_only=False)
        values = dict(saved["infos"]["run_config"])
    except (OSError, RuntimeError, KeyError, TypeError, EOFError, pickle.UnpicklingError) as error:
        raise ValueError(f"{checkpoint_path} is not an agents.train checkpoint: "
                         f"{type(error).__name__}: {error}") from error
    used = {k: values[k] for k, off in REMOVED_OPTIONS.items() if k in values and values[k] != off}
    if used:
        raise ValueError(f"{checkpoint_path} was trained with {used}: options since removed "
                         f"(AR(1) exploration noise, a bounded mean, an action-bound penalty, "
                         f"symmetry augmentation), so this code cannot load it as trained")
    known = {f.name for f in dataclasses.fields(TrainConfig)}
    values = {k: v for k, v in values.items() if k in known}
    values["ppo"] = PPOConfig(**values.get("ppo", {}))
    values["hidden_dims"] = tuple(values.get("hidden_dims", TrainConfig.hidden_dims))
    if not os.path.exists(values.get("encoder_path", "")):  # trained in another checkout
        values["encoder_path"] = ENCODER_PATH
    return TrainConfig(**values)


def export_checkpoint(checkpoint_path: str, out_dir: str) -> float:
    """Writes out_dir/policy.pt and policy.onnx; returns the largest action difference."""
    config = dataclasses.replace(run_config_of(checkpoint_path), num_envs=EXPORT_ENVS,
                                 num_workers=0, device="cpu")
    os.makedirs(out_dir, exist_ok=True)
    env = make_env(config)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the model
            runner = CheckpointingRunner(env, copy.deepcopy(config.rsl_rl_cfg("export")), None,
                                         config)
        runner.load(checkpoint_path)
        return export_and_verify(runner, env, out_dir)
    finally:
        env.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint")
    parser.add_argument("--out", required=True, help="directory for policy.pt and policy.onnx")
    args = parser.parse_args()
    error = export_checkpoint(args.checkpoint, args.out)
    print(f"exported {args.checkpoint} to {args.out} (max action difference {error:.2g})")


if __name__ == "__main__":
    main()
