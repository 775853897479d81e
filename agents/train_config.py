"""Training configuration: PPO settings, presets and the run config (paper values by default).

`TrainConfig.rsl_rl_cfg` turns a run config into rsl-rl 5.x's train_cfg dict; agents.train runs it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from agents import observation_groups
from agents.heightmap_autoencoder import ENCODER_PATH
from loco_suite.tasks.actions import ActionConfig

DISTRIBUTIONS = ("gaussian", "beta")
REMOVED_OPTIONS = {"noise_correlation": 0.0, "mean_bound": 0.0, "action_bound_penalty": 0.0,
                   "symmetry_augmentation": False}
"""Removed run-config fields with the value that meant "off", the only one a saved run config
may hold (agents.export)."""


@dataclass(frozen=True)
class PPOConfig:
    """rsl-rl PPO settings; defaults are the `fast` preset (legged_gym's adaptive-KL PPO)."""

    learning_rate: float = 1e-3
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    clip_param: float = 0.2
    gamma: float = 0.99
    lam: float = 0.95
    value_loss_coef: float = 1.0
    entropy_coef: float = 0.005
    max_grad_norm: float = 1.0
    schedule: str = "adaptive"
    desired_kl: float = 0.01


@dataclass(frozen=True)
class Preset:
    """PPO settings plus the rollout length and action distribution they were tuned with."""

    ppo: PPOConfig
    num_envs: int
    num_steps_per_env: int
    distribution: str


PRESETS = {
    # The paper's SB3 run mapped onto rsl-rl (gamma 0.95: the paper's table; its code: 0.99).
    "paper": Preset(PPOConfig(learning_rate=3e-5, num_learning_epochs=20, num_mini_batches=32,
                              clip_param=0.4, gamma=0.95, lam=0.9, value_loss_coef=0.5,
                              entropy_coef=0.0, max_grad_norm=0.5, schedule="fixed"),
                    num_envs=64, num_steps_per_env=512, distribution="gaussian"),
    # Short rollouts, few epochs, adaptive learning rate: many more updates per sample; the
    # shipped recipes' rollout length and action distribution (docs/training.md).
    "fast": Preset(PPOConfig(), num_envs=64, num_steps_per_env=48, distribution="beta"),
}


@dataclass(frozen=True)
class TrainConfig:
    """One training run. Paper network: 2 x 256 (ReLU there; ELU here, as rsl-rl's default)."""

    task: str = "curriculum_trot"
    task_kwargs: dict = field(default_factory=dict)
    preset: str = "fast"
    num_envs: int = 64
    num_workers: int | None = None
    seed: int = 0
    iterations: int = 1500
    num_steps_per_env: int = 48
    save_interval: int = 25
    hidden_dims: tuple[int, ...] = (256, 256)
    activation: str = "elu"
    init_std: float = 0.3
    batched_stepping: bool = True
    """Step each worker's `Locomotion` sub-envs as one `LocomotionBatch` (same MDP, ~1.7x
    faster); False: one by one through composer."""
    distribution: str = "beta"
    """Beta scaled to the task's +-clip_rad (no mean in the clipped region, where PPO has no
    gradient; Chou et al. 2017), or Gaussian, clipped by the task (the `paper` preset)."""
    mirror_loss_coef: float = 0.0
    """Weight of the mirror loss |pi(mirror(o)) - mirror(pi(o))|^2 (0: none, the paper)."""
    encoder_path: str = ENCODER_PATH
    device: str = "cpu"
    ppo: PPOConfig = field(default_factory=PPOConfig)

    def __post_init__(self) -> None:
        """Rejects bad settings before any worker starts."""
        if self.distribution not in DISTRIBUTIONS:
            raise ValueError(f"distribution must be one of {DISTRIBUTIONS}, "
                             f"got {self.distribution!r}")
        if not (math.isfinite(self.mirror_loss_coef) and self.mirror_loss_coef >= 0.0):
            raise ValueError(f"mirror_loss_coef must be finite and >= 0 (0: none), "
                             f"got {self.mirror_loss_coef}")

    @property
    def action_clip_rad(self) -> float:
        """The task's action clip (ActionConfig.clip_rad, or the task_kwargs override)."""
        actions = self.task_kwargs.get("actions") or {}
        return float(actions.get("clip_rad", ActionConfig().clip_rad))

    @classmethod
    def from_preset(cls, preset: str, **overrides) -> TrainConfig:
        """A config with a preset's PPO settings, env count and rollout length."""
        if preset not in PRESETS:
            raise ValueError(f"unknown preset {preset!r}; valid presets: {sorted(PRESETS)}")
        chosen = PRESETS[preset]
        values = {"preset": preset, "ppo": chosen.ppo, "num_envs": chosen.num_envs,
                  "num_steps_per_env": chosen.num_steps_per_env,
                  "distribution": chosen.distribution}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)

    def rsl_rl_cfg(self, run_name: str) -> dict:
        """The rsl-rl 5.x train_cfg dict."""
        model = {"hidden_dims": list(self.hidden_dims), "activation": self.activation,
                 "obs_normalization": True,
                 "class_name": "agents.models:EncodedMLPModel",
                 "heightmap_start": observation_groups.POLICY_HEIGHTMAP_START,
                 "encoder_path": self.encoder_path}
        distribution = {"class_name": "GaussianDistribution", "init_std": self.init_std,
                        "std_type": "scalar"}
        if self.distribution == "beta":
            clip = self.action_clip_rad
            distribution = {"class_name": "BetaDistribution", "action_range": (-clip, clip)}
        actor = dict(model, distribution_cfg=distribution)
        algorithm = {"class_name": "PPO", **dataclasses.asdict(self.ppo)}
        if self.mirror_loss_coef > 0.0:
            algorithm["class_name"] = "agents.symmetry:MirrorPPO"
            algorithm["symmetry_cfg"] = {  # rsl-rl's Symmetry needs the function for its loss
                "data_augmentation_func": "agents.symmetry:mirror_augment",
                "use_data_augmentation": False, "use_mirror_loss": True,
                "mirror_loss_coeff": self.mirror_loss_coef}
        return {
            "num_steps_per_env": self.num_steps_per_env, "save_interval": self.save_interval,
            "obs_groups": {"actor": ["policy"], "critic": ["policy", "privileged"]},
            "logger": "tensorboard", "run_name": run_name, "check_for_nan": True,
            "actor": actor, "critic": dict(model),
            "algorithm": algorithm,
        }
