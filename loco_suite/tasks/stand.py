"""`flat_stand`: hold the nominal stand."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf

from loco_suite.arenas.base import LocoArena
from loco_suite.tasks.base import LocoTask, TimingConfig
from loco_suite.walkers.a1 import A1, STAND_POSE_RAD


@dataclass(frozen=True)
class StandConfig:
    """Stand-task settings: reward = uprightness x Gaussian of the trunk height error."""

    target_height_m: float = 0.27
    height_tolerance_m: float = 0.05
    action_bound_rad: float = 0.5
    timing: TimingConfig = field(default_factory=TimingConfig)


class Stand(LocoTask):
    """Hold (0, 0.9, -1.8) per leg with the trunk level at about 0.27 m."""

    def __init__(self, walker: A1, arena: LocoArena, config: StandConfig = StandConfig()) -> None:
        super().__init__(walker, arena, timing=config.timing)
        self._config = config
        for obs in walker.observables.proprioception + [walker.observables.foot_contacts]:
            obs.enabled = True

    @property
    def config(self) -> StandConfig:
        return self._config

    def action_spec(self, physics: mjcf.Physics):
        return self.joint_target_spec(self._config.action_bound_rad)

    def before_step(self, physics: mjcf.Physics, action, random_state) -> None:
        bound = self._config.action_bound_rad
        offsets = np.clip(np.nan_to_num(np.asarray(action, float), nan=0.0), -bound, bound)
        self._walker.set_joint_targets(physics, STAND_POSE_RAD + offsets)

    def get_reward(self, physics: mjcf.Physics) -> float:
        height = self._walker.base_position(physics)[2]
        error = (height - self._config.target_height_m) / self._config.height_tolerance_m
        upright = max(self.upright_z(physics), 0.0)
        return float(upright * np.exp(-(error**2)))
