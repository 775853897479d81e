"""rsl-rl models whose input passes the raw heightmap through the frozen encoder first.

The 268-vector's raw 192-ray front heightmap (after 76 floats) is replaced by the encoder's
32-float latent (paper: 108 floats into the MLP), so an exported policy takes raw observations.
"""

from __future__ import annotations

import copy

import torch
from rsl_rl.models import MLPModel
from tensordict import TensorDict
from torch import nn

from agents.heightmap_autoencoder import ENCODER_PATH, LATENT_DIM, NUM_RAYS, load_encoder
from agents.observation_groups import POLICY_HEIGHTMAP_START as HEIGHTMAP_START
from loco_suite.tasks import observation_layout as layout

HEIGHTMAP_SIZE = layout.field(layout.HEIGHTMAP).size
"""The front heightmap's readings (192) from HEIGHTMAP_START (76) on: the encoder's input."""
if HEIGHTMAP_SIZE != NUM_RAYS:
    raise ImportError(f"the policy's heightmap has {HEIGHTMAP_SIZE} rays, the encoder takes "
                      f"{NUM_RAYS}")


class _EncodeHeightmap(nn.Module):
    """x (..., D) with the heightmap at heightmap_start -> (..., D - 192 + 32), latent last."""

    def __init__(self, encoder: nn.Module, heightmap_start: int) -> None:
        super().__init__()
        self.encoder = encoder
        self.heightmap_start = heightmap_start
        self.heightmap_end = heightmap_start + HEIGHTMAP_SIZE  # attributes, for TorchScript

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        start, end = self.heightmap_start, self.heightmap_end
        return torch.cat([x[..., :start], x[..., end:], self.encoder(x[..., start:end])], dim=-1)


class EncodedMLPModel(MLPModel):
    """`MLPModel` with the frozen heightmap encoder in front of normalisation and the MLP."""

    def __init__(self, obs: TensorDict, obs_groups: dict[str, list[str]], obs_set: str,
                 output_dim: int, *, heightmap_start: int = HEIGHTMAP_START,
                 encoder_path: str = ENCODER_PATH, **kwargs) -> None:
        self._heightmap_start = heightmap_start
        self._encoder_path = encoder_path
        super().__init__(obs, obs_groups, obs_set, output_dim, **kwargs)
        if self.obs_dim < heightmap_start + HEIGHTMAP_SIZE:
            raise ValueError(f"observation of size {self.obs_dim} has no {HEIGHTMAP_SIZE}-ray "
                             f"heightmap at index {heightmap_start}")
        self.encode = _EncodeHeightmap(load_encoder(encoder_path), heightmap_start)
        if self.obs_normalization:  # the normaliser sees the encoded input
            self.obs_normalizer = type(self.obs_normalizer)(self._get_latent_dim())

    def _get_latent_dim(self) -> int:
        return self.obs_dim - HEIGHTMAP_SIZE + LATENT_DIM

    def _encoded(self, obs: TensorDict) -> torch.Tensor:
        with torch.no_grad():
            return self.encode(torch.cat([obs[group] for group in self.obs_groups], dim=-1))

    def get_latent(self, obs: TensorDict, masks=None, hidden_state=None) -> torch.Tensor:
        return self.obs_normalizer(self._encoded(obs))

    def update_normalization(self, obs: TensorDict) -> None:
        if self.obs_normalization:
            self.obs_normalizer.update(self._encoded(obs))

    def as_jit(self) -> nn.Module:
        return _ExportModel(self)

    def as_onnx(self, verbose: bool = False) -> nn.Module:
        return _ExportModel(self, verbose)


class _ExportModel(nn.Module):
    """Deterministic policy on raw concatenated observations: encoder, normaliser, MLP."""

    is_recurrent: bool = False

    def __init__(self, model: EncodedMLPModel, verbose: bool = False) -> None:
        super().__init__()
        self.verbose = verbose
        self.encode = copy.deepcopy(model.encode)
        self.obs_normalizer = copy.deepcopy(model.obs_normalizer)
        self.mlp = copy.deepcopy(model.mlp)
        if model.distribution is not None:
            self.deterministic_output = model.distribution.as_deterministic_output_module()
        else:
            self.deterministic_output = nn.Identity()
        self.input_size = model.obs_dim

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.deterministic_output(self.mlp(self.obs_normalizer(self.encode(x))))

    @torch.jit.export
    def reset(self) -> None:
        """No recurrent state."""

    def get_dummy_inputs(self) -> tuple[torch.Tensor]:
        return (torch.zeros(1, self.input_size),)

    @property
    def input_names(self) -> list[str]:
        return ["obs"]

    @property
    def output_names(self) -> list[str]:
        return ["actions"]
