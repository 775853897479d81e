"""Drive any loco_suite environment with an exported policy, no torch knowledge needed.

    policy = agents.policy.load("agents/pretrained")      # or a policy.pt / policy.onnx
    action = policy(timestep.observation)                  # dm_env observation dict -> (12,)

The export takes the paper's raw 268-float observation (encoder and normaliser inside), then
any rear heightmap's readings (`rear_heightmap=True`: 64, "body": 112).
"""

from __future__ import annotations

import json
import os
import pickle
import re
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from loco_suite.deploy.controller import (
    manifest_task_kwargs,
    read_manifest,
    trained_steering_time_constant_s,
)
from loco_suite.deploy.onnx_policy import OnnxPolicy
from loco_suite.tasks.observation_layout import policy_size
from loco_suite.tasks.observations import policy_observation
from loco_suite.walkers.ray_grid import REAR_RAY_GRIDS

POLICY_FILES = ("policy.pt", "policy.onnx")
PRETRAINED_DIR = os.path.join(os.path.dirname(__file__), "pretrained")
"""The shipped policies and heightmap encoder."""
SHIPPED_POLICY = os.path.join(PRETRAINED_DIR, "trot")
"""The shipped paper-observation policy: the demos' default."""
RUN_SUMMARY = "summary.json"
"""What `agents.train` writes in a run directory; its "checkpoint" names the final one."""
TRAINED_TASK = "trained_task.json"
"""Written beside every export: the task and keywords the policy was trained on, which its
evaluation and deployment repeat."""
CHECKPOINT_PATTERN = re.compile(r"model_(\d+)\.pt$")
"""A training checkpoint's file name (`agents.train` writes them), its iteration the group."""
PAPER_INPUT_SIZE = policy_size(False)
"""The paper's observation vector (`paper_observation`): 268 floats."""
REAR_INPUT_SIZE = policy_size(True)
"""With the rear heightmap appended (`policy_observation`): 332 floats."""
REAR_HEIGHTMAP_BY_INPUT_SIZE: dict[int, bool | str] = {
    PAPER_INPUT_SIZE: False, REAR_INPUT_SIZE: True,
    **{policy_size(name): name for name in REAR_RAY_GRIDS if policy_size(name) != REAR_INPUT_SIZE}}
"""The task's `rear_heightmap` for each policy input size (268: off, 332: True, 380: "body")."""


def _export_hint(path: str) -> str:
    """What to do with a .pt file that is not an export."""
    if CHECKPOINT_PATTERN.fullmatch(os.path.basename(path)):
        return (f"it looks like a training checkpoint; export it with `python -m agents.export "
                f"{path} --out DIR` and pass DIR, or pass its run directory "
                f"{os.path.dirname(path) or '.'!r}, whose policy.pt is the run's final export")
    return "pass a policy.pt or policy.onnx that agents.train or agents.export wrote"


class Policy:
    """obs dict -> deterministic action (12,) float64, from a TorchScript or ONNX file."""

    def __init__(self, path: str) -> None:
        self.path = path
        if path.endswith(".onnx"):
            self._onnx = OnnxPolicy(path)  # the deploy side's runner (no torch)
            self.input_size = self._onnx.input_size
            self._run = self._onnx
        elif path.endswith(".pt"):
            import torch

            # One small MLP per call: torch's thread pool costs 15x more than it saves.
            torch.set_num_threads(1)
            try:
                with warnings.catch_warnings():  # TorchScript is deprecated, still the best
                    warnings.simplefilter("ignore", DeprecationWarning)  # CPU-only format
                    self._module = torch.jit.load(path, map_location="cpu").eval()
            except RuntimeError as error:
                raise ValueError(f"{path} is not an exported TorchScript policy: "
                                 f"{_export_hint(path)} ({error})") from error
            self._torch = torch
            self.input_size = int(self._module.input_size)
            self._run = self._run_torch
        else:
            raise ValueError(f"unknown policy file type {path!r}; expected one of {POLICY_FILES}")
        self.steering_time_constant_s = manifest_steering_time_constant_s(path)
        """The `steering_time_constant_s` trained with, from its manifest (None: none)."""
        trained = trained_task_kwargs(path)
        self.actions: dict[str, Any] = dict(trained.get("actions") or {})
        """The `ActionConfig` overrides trained with: part of its action pipeline anywhere."""
        kp = trained.get("kp_nm_per_rad")
        self.kp_nm_per_rad: tuple[float, ...] | None = None if kp is None else tuple(kp)
        """The (hip, thigh, calf) PD stiffness it was trained with (None: the paper's)."""
        if self.input_size not in REAR_HEIGHTMAP_BY_INPUT_SIZE:
            raise ValueError(f"{path} takes {self.input_size} inputs; loco_suite policies take "
                             f"{PAPER_INPUT_SIZE} (the paper's) or, with a rear heightmap, "
                             f"{sorted(REAR_HEIGHTMAP_BY_INPUT_SIZE)[1:]}")

    @property
    def rear_heightmap(self) -> bool | str:
        """The `rear_heightmap` the policy was trained with (False, True or "body")."""
        return REAR_HEIGHTMAP_BY_INPUT_SIZE[self.input_size]

    @property
    def observes_rear_heightmap(self) -> bool:
        """Whether the policy was trained with a rear heightmap (`rear_heightmap` not False)."""
        return self.rear_heightmap is not False

    def _run_torch(self, x: np.ndarray) -> np.ndarray:
        with self._torch.no_grad():
            batch = self._torch.as_tensor(x, dtype=self._torch.float32)[None]
            return self._module(batch)[0].numpy()

    def vector(self, observation_vector: np.ndarray) -> np.ndarray:
        """Action for one observation vector (`input_size` floats)."""
        x = np.asarray(observation_vector, np.float32)
        if x.shape != (self.input_size,):
            hint = (f" (it was trained with the rear heightmap: load the task with "
                    f"rear_heightmap={self.rear_heightmap!r})" if self.observes_rear_heightmap
                    else "")
            raise ValueError(f"{self.path} takes {self.input_size} observation floats, got "
                             f"shape {x.shape}{hint}")
        return np.asarray(self._run(x), np.float64)

    def vectors(self, observation_vectors: np.ndarray) -> np.ndarray:
        """Actions (n, 12) for n observation vectors (n, 268), e.g. of a `LocomotionBatch`."""
        x = np.asarray(observation_vectors, np.float32)
        if isinstance(self._run, OnnxPolicy):
            return np.stack([self.vector(row) for row in x])
        with self._torch.no_grad():
            return self._module(self._torch.as_tensor(x)).numpy().astype(np.float64)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.vector(policy_observation(observation))


def manifest_steering_time_constant_s(policy_path: str) -> float | None:
    """The steering time constant (s) named by the manifest.json in or beside a policy (None
    where there is none)."""
    manifest = read_manifest(policy_path)
    return None if manifest is None else trained_steering_time_constant_s(manifest)


def trained_task_kwargs(policy_path: str) -> dict[str, Any]:
    """The task keywords a policy was trained with: its manifest's, else its `TRAINED_TASK`,
    else its run's final checkpoint's; {} where none is beside it (warning if unreadable)."""
    manifest = read_manifest(policy_path)
    if manifest is not None:
        return manifest_task_kwargs(manifest)
    folder = policy_path if os.path.isdir(policy_path) else os.path.dirname(policy_path)
    trained_task = os.path.join(folder, TRAINED_TASK)
    if os.path.isfile(trained_task):
        with open(trained_task) as f:
            return dict(json.load(f).get("task_kwargs") or {})
    final = read_summary(folder).get("checkpoint")
    checkpoint = os.path.join(folder, os.path.basename(final or ""))
    if not final or not os.path.isfile(checkpoint):
        return {}
    import torch

    try:
        saved = torch.load(checkpoint, map_location="cpu", weights_only=False)
        return dict(saved["infos"]["run_config"].get("task_kwargs") or {})
    except (OSError, RuntimeError, EOFError, KeyError, TypeError, AttributeError,
            pickle.UnpicklingError) as error:
        warnings.warn(f"cannot read the task {policy_path} was trained with from {checkpoint} "
                      f"({type(error).__name__}: {error}); it runs with the task's defaults",
                      stacklevel=2)
        return {}


def read_summary(run_dir: str) -> dict:
    """The `RUN_SUMMARY` that `agents.train` wrote in `run_dir`, or {} if it has none."""
    path = os.path.join(run_dir, RUN_SUMMARY)
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        return json.load(f)


def load(path: str) -> Policy:
    """A policy from a file, or from a directory holding policy.pt or policy.onnx."""
    if os.path.isdir(path):
        for name in POLICY_FILES:
            candidate = os.path.join(path, name)
            if os.path.exists(candidate):
                return Policy(candidate)
        raise FileNotFoundError(f"no {' or '.join(POLICY_FILES)} in {path}")
    if not os.path.exists(path):
        raise FileNotFoundError(f"no policy file {path}")
    return Policy(path)
