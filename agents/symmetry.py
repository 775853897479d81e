"""Left-right mirror of the A1's observations and actions, for rsl-rl's symmetry extension.

The A1, the terrains and the trot are symmetric under y -> -y (FR <-> FL, RR <-> RL), but a policy
may settle on a lopsided gait; rsl-rl's `Symmetry` (Mittal et al., ICRA 2024) penalises
pi(mirror(o)) != mirror(pi(o)), and :class:`MirrorPPO` trains with that mirror loss.
"""

from __future__ import annotations

import numpy as np
import torch
from rsl_rl.algorithms import PPO
from rsl_rl.extensions import Symmetry
from rsl_rl.models import MLPModel
from rsl_rl.storage import RolloutStorage
from tensordict import TensorDict
from torch import nn

from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks.observation_layout import MIRROR_LEG  # noqa: F401 (1, 0, 3, 2)
from loco_suite.walkers.ray_grid import REAR_RAY_GRIDS

# Index and sign maps from the observation table's per-field mirror descriptions.
PRIVILEGED_INDEX, PRIVILEGED_SIGNS = layout.mirror_maps(layout.PRIVILEGED_OBSERVATION)
ACTION_INDEX, ACTION_SIGNS = layout.step_mirror_maps(layout.field(layout.JOINT_ANGLES))
"""The 12 joint actions: in the joint angles' order, mirrored as one step of them."""


_MAPS = {"policy": {layout.policy_size(grid): layout.mirror_maps(layout.policy_fields(grid))
                    for grid in (False, *REAR_RAY_GRIDS.values())},
         "privileged": {PRIVILEGED_INDEX.size: (PRIVILEGED_INDEX, PRIVILEGED_SIGNS)}}
"""Per observation group, its (index, signs) maps by the group's vector size."""


def _group_maps(key: str, size: int) -> tuple[np.ndarray, np.ndarray]:
    """The mirror maps of observation group `key` for vectors of `size` entries."""
    by_size = _MAPS[key]
    if size not in by_size:
        raise ValueError(f"expected {' or '.join(map(str, sorted(by_size)))} entries in the "
                         f"last axis of {key!r}, got {size}")
    return by_size[size]


def _mirror(values: torch.Tensor, index: np.ndarray, signs: np.ndarray) -> torch.Tensor:
    """values[..., index] * signs: the mirror image of a batch of vectors."""
    if values.shape[-1] != index.size:
        raise ValueError(f"expected {index.size} entries in the last axis, got {values.shape[-1]}")
    index_t = torch.as_tensor(index, device=values.device)
    signs_t = torch.as_tensor(signs, dtype=values.dtype, device=values.device)
    # index_select: 5-6x faster than values[..., index_t] on a mini-batch (benchmarks/NOTES.md)
    return torch.index_select(values, -1, index_t) * signs_t


def mirror_observations(obs: TensorDict) -> TensorDict:
    """The mirror image of every group ("policy", "privileged") of an observation batch."""
    groups = list(obs.keys())  # iterating a TensorDict runs over its batch, not its keys
    unknown = sorted(set(groups) - set(_MAPS))
    if unknown:
        raise ValueError(f"no mirror for observation groups {unknown}; known: {sorted(_MAPS)}")
    return TensorDict({key: _mirror(obs[key], *_group_maps(key, obs[key].shape[-1]))
                       for key in groups},
                      batch_size=obs.batch_size, device=obs.device)


def mirror_actions(actions: torch.Tensor) -> torch.Tensor:
    """The mirror image of a batch of 12 joint actions (offsets from a symmetric pose)."""
    return _mirror(actions, ACTION_INDEX, ACTION_SIGNS)


def mirror_augment(env=None, obs: TensorDict | None = None, actions: torch.Tensor | None = None
                   ) -> tuple[TensorDict | None, torch.Tensor | None]:
    """rsl-rl's `data_augmentation_func`, which its mirror loss calls: [originals; mirror
    images] of what is given (either may be None; `env` is unused)."""
    obs_out = None if obs is None else torch.cat([obs, mirror_observations(obs)], dim=0)
    actions_out = None if actions is None else torch.cat([actions, mirror_actions(actions)],
                                                         dim=0)
    return obs_out, actions_out


class MirrorSymmetry(Symmetry):
    """rsl-rl's `Symmetry` whose mirror loss reuses PPO's forward pass of the originals (they
    enter detached) and runs the actor over the mirror images alone: the same loss and
    gradient, one actor pass fewer per mini-batch. No mirrored-sample augmentation."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.use_data_augmentation:
            raise ValueError("MirrorSymmetry has the mirror loss only: mirrored-sample "
                             "augmentation was removed (use_data_augmentation must be False)")

    def compute_loss(self, actor: MLPModel, batch: RolloutStorage.Batch,
                     original_batch_size: int) -> torch.Tensor:
        """|pi(mirror(o)) - mirror(pi(o))|^2 over the originals o, after PPO's forward pass."""
        n = original_batch_size
        means = actor.distribution.mean
        _, targets = self.data_augmentation_func(env=self.env, obs=None,
                                                 actions=means[:n].detach())
        observations, _ = self.data_augmentation_func(env=self.env, obs=batch.observations,
                                                      actions=None)
        mirrored_means = actor(observations[n:])
        loss = nn.functional.mse_loss(mirrored_means, targets[n:])
        return loss if self.use_mirror_loss else loss.detach()


class MirrorPPO(PPO):
    """rsl-rl's PPO with `MirrorSymmetry` in place of its `Symmetry`: the same updates."""

    def __init__(self, *args, symmetry_cfg: dict | None = None, **kwargs) -> None:
        super().__init__(*args, symmetry_cfg=symmetry_cfg, **kwargs)
        if symmetry_cfg:
            self.symmetry = MirrorSymmetry(**symmetry_cfg)
