"""`OnnxPolicy`: an exported policy.onnx (encoder and normaliser inside) run by onnxruntime.

What a robot needs of the training side: `pip install onnxruntime`, no torch.
"""

from __future__ import annotations

import os

import numpy as np


class OnnxPolicy:
    """Flat observation (`input_size`,) -> deterministic action (12,) float64, on the CPU."""

    def __init__(self, path: str) -> None:
        if not os.path.isfile(path):
            raise FileNotFoundError(f"no policy file {path} (an agents.train export's "
                                    f"policy.onnx)")
        try:
            import onnxruntime
        except ImportError as error:
            raise ImportError("running a policy.onnx needs onnxruntime: pip install "
                              "onnxruntime (or loco-suite[deploy])") from error
        self.path = path
        self._session = onnxruntime.InferenceSession(path, providers=["CPUExecutionProvider"])
        inputs = self._session.get_inputs()[0]
        self._input = inputs.name
        self.input_size = int(inputs.shape[-1])
        """Floats of the observation the policy takes (268, 332 or 380)."""

    def __call__(self, observation_vector: np.ndarray) -> np.ndarray:
        x = np.asarray(observation_vector, np.float32)
        if x.shape != (self.input_size,):
            raise ValueError(f"{self.path} takes {self.input_size} observation floats, got "
                             f"shape {x.shape}")
        return np.asarray(self._session.run(None, {self._input: x[None]})[0][0], np.float64)
