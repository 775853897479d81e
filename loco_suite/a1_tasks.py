"""The A1's registered tasks; each factory's keyword arguments override its default config."""

from __future__ import annotations

from typing import Any

from loco_suite.arenas import Flat
from loco_suite.environment import LocoEnvironment
from loco_suite.registry import override_config, register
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
