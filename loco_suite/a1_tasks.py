"""The A1's registered tasks; each factory's keyword arguments override its default config."""

from __future__ import annotations

from typing import Any

from loco_suite.arenas import Flat
from loco_suite.environment import LocoEnvironment
from loco_suite.registry import override_config, register
from loco_suite.tasks.locomotion import Locomotion, LocomotionConfig
from loco_suite.tasks.stand import Stand, StandConfig
from loco_suite.walkers import A1


def default_stand_config() -> StandConfig:
    return StandConfig()


@register("a1", "flat_stand", "flat", "stand")
def flat_stand(seed: int | None = None, **overrides: Any) -> LocoEnvironment:
    """Hold the nominal stand on flat ground (1000 control steps at 40 Hz over 1 ms physics)."""
    config = override_config(default_stand_config(), overrides)
    task = Stand(A1(), Flat(), config)
    return LocoEnvironment(task, time_limit=config.timing.time_limit_s, random_state=seed)


def default_locomotion_config(gait: str = "trot") -> LocomotionConfig:
    """The paper's training setup: commands sampled per episode, 1x sensor noise."""
    duty = {"walk": 0.75}.get(gait, 0.5)
    return LocomotionConfig(gait=gait, duty_factor=duty)


def _locomotion_env(arena, config: LocomotionConfig, seed: int | None) -> LocoEnvironment:
    task = Locomotion(A1(), arena, config)
    return LocoEnvironment(task, time_limit=config.timing.time_limit_s, random_state=seed)


def _register_flat_gait(gait: str) -> None:
    @register("a1", f"flat_{gait}", "flat", "locomotion", gait)
    def factory(seed: int | None = None, **overrides: Any) -> LocoEnvironment:
        config = override_config(default_locomotion_config(gait), overrides)
        return _locomotion_env(Flat(), config, seed)

    factory.__doc__ = f"The paper's CPG-guided task with a {gait} reference on flat ground."


for _gait in ("trot", "walk", "pace", "bound"):
    _register_flat_gait(_gait)
