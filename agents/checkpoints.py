"""Training checkpoints on disk: atomic writes, the newest complete one, the models alone."""

from __future__ import annotations

import os
import pickle
import warnings

import torch

from agents.policy import CHECKPOINT_PATTERN

MODEL_KEYS = ("actor_state_dict", "critic_state_dict")
"""The models of an rsl-rl actor-critic checkpoint."""
OPTIMISER_KEY = "optimizer_state_dict"
WALL_CLOCK_KEY = "wall_clock_s_total"
"""Checkpoint infos: the run's wall-clock up to the save, earlier stages and killed runs
included."""
LOAD_ERRORS = (OSError, EOFError, RuntimeError, ValueError, pickle.UnpicklingError)
"""What `torch.load` raises for an empty, truncated or foreign file."""


def models_without_optimiser(checkpoint: dict, name: str = "the checkpoint") -> dict:
    """A shallow copy of `checkpoint` less its optimiser state; ValueError unless it is an
    rsl-rl actor-critic checkpoint."""
    missing = [key for key in MODEL_KEYS if key not in checkpoint]
    if missing:
        raise ValueError(f"{name} is not an rsl-rl actor-critic checkpoint: no {missing}")
    return {key: value for key, value in checkpoint.items() if key != OPTIMISER_KEY}


def atomic_torch_save(obj, path: str) -> None:
    """`torch.save` to a temporary file, fsynced and renamed: `path` is never half written."""
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "wb") as f:
        torch.save(obj, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    directory = os.open(os.path.dirname(os.path.abspath(path)), os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)


def run_checkpoints(run_dir: str) -> dict[int, str]:
    """Iteration -> path of every `model_<iteration>.pt` in `run_dir`, complete or not."""
    if not os.path.isdir(run_dir):
        raise FileNotFoundError(f"no run directory {run_dir}")
    found = {}
    for name in os.listdir(run_dir):
        if match := CHECKPOINT_PATTERN.fullmatch(name):
            found[int(match.group(1))] = os.path.join(run_dir, name)
    return dict(sorted(found.items()))


def checkpoint_damage(path: str) -> str | None:
    """Why the checkpoint at `path` cannot be resumed from (None if it loads as one)."""
    try:
        checkpoint = torch.load(path, map_location="cpu", weights_only=False)
    except LOAD_ERRORS as error:
        return f"{type(error).__name__}: {error}"
    if not isinstance(checkpoint, dict) or any(key not in checkpoint for key in MODEL_KEYS):
        return f"not an rsl-rl actor-critic checkpoint (no {list(MODEL_KEYS)})"
    return None


def latest_checkpoint(log_dir: str) -> str | None:
    """The newest complete checkpoint model_<iteration>.pt in log_dir (None if none); newer
    damaged ones (a full disk, a copy cut short) are skipped with a warning."""
    if not os.path.isdir(log_dir):
        return None
    for path in reversed(run_checkpoints(log_dir).values()):
        damage = checkpoint_damage(path)
        if damage is None:
            return path
        warnings.warn(f"skipping damaged checkpoint {path} ({damage}); resuming from an "
                      f"older one", stacklevel=2)
    return None
