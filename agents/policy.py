"""Drive any loco_suite environment with an exported policy, no torch knowledge needed.

    policy = agents.policy.load("agents/pretrained")      # or a policy.pt / policy.onnx
    action = policy(timestep.observation)                  # dm_env observation dict -> (12,)

The exported policy takes the paper's raw 268-float observation (heightmap in metres; the
frozen encoder, the observation normaliser and the MLP are inside the file).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping

import numpy as np

from loco_suite.tasks.observations import paper_observation

POLICY_FILES = ("policy.pt", "policy.onnx")


class Policy:
    """obs dict -> deterministic action (12,) float64, from a TorchScript or ONNX file."""

    def __init__(self, path: str) -> None:
        self.path = path
        if path.endswith(".onnx"):
            import onnxruntime

            self._session = onnxruntime.InferenceSession(path, providers=["CPUExecutionProvider"])
            self._input = self._session.get_inputs()[0].name
            self._run = self._run_onnx
        elif path.endswith(".pt"):
            import torch

            # One small MLP per call: torch's thread pool costs 15x more than it saves.
            torch.set_num_threads(1)
            try:
                with warnings.catch_warnings():  # TorchScript is deprecated, still the best
                    warnings.simplefilter("ignore", DeprecationWarning)  # CPU-only format
                    self._module = torch.jit.load(path, map_location="cpu").eval()
            except RuntimeError as error:
                raise ValueError(f"{path} is not an exported TorchScript policy (export one with "
                                 f"agents.train): {error}") from error
            self._torch = torch
            self._run = self._run_torch
        else:
            raise ValueError(f"unknown policy file type {path!r}; expected one of {POLICY_FILES}")

    def _run_onnx(self, x: np.ndarray) -> np.ndarray:
        return self._session.run(None, {self._input: x[None].astype(np.float32)})[0][0]

    def _run_torch(self, x: np.ndarray) -> np.ndarray:
        with self._torch.no_grad():
            batch = self._torch.as_tensor(x, dtype=self._torch.float32)[None]
            return self._module(batch)[0].numpy()

    def vector(self, observation_vector: np.ndarray) -> np.ndarray:
        """Action for the paper's 268-float observation vector."""
        return np.asarray(self._run(np.asarray(observation_vector, np.float32)), np.float64)

    def vectors(self, observation_vectors: np.ndarray) -> np.ndarray:
        """Actions (n, 12) for n observation vectors (n, 268), e.g. of a `LocomotionBatch`."""
        x = np.asarray(observation_vectors, np.float32)
        if self._run is self._run_onnx:
            return np.stack([self.vector(row) for row in x])
        with self._torch.no_grad():
            return self._module(self._torch.as_tensor(x)).numpy().astype(np.float64)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.vector(paper_observation(observation))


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
