"""The A1's registered tasks; each factory's keyword arguments override its default config."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

from loco_suite.arenas import Flat, Heightfield, Hurdles, Platforms, SingleTerrain, Stairs
from loco_suite.arenas.mixed import MixedTerrain
from loco_suite.arenas.terrain_kinds import KINDS, TerrainConfig
from loco_suite.registry import override_config, register
from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks.base import LocoTask
from loco_suite.tasks.curriculum import Curriculum, CurriculumConfig
from loco_suite.tasks.locomotion import Locomotion, LocomotionConfig
from loco_suite.tasks.stand import Stand, StandConfig
from loco_suite.tasks.terrain_curriculum import CurriculumLocomotion
from loco_suite.walkers.a1 import A1


@register("a1", "flat_stand", "flat", "stand")
def flat_stand(seed: int | None = None, **overrides: Any) -> LocoEnvironment:
    """Hold the nominal stand on flat ground (1000 control steps at 40 Hz over 1 ms physics)."""
    return _environment(Stand(A1(), Flat(), override_config(StandConfig(), overrides)), seed)


def default_locomotion_config(gait: str = "trot") -> LocomotionConfig:
    """The paper's training setup: commands sampled per episode, 1x sensor noise."""
    duty = {"walk": 0.75}.get(gait, 0.5)
    return LocomotionConfig(gait=gait, duty_factor=duty)


def _environment(task: LocoTask, seed: int | None) -> LocoEnvironment:
    """The task's environment, its episodes `task.timing` long."""
    return LocoEnvironment(task, time_limit=task.timing.time_limit_s, random_state=seed)


def _register_flat_gait(gait: str) -> None:
    @register("a1", f"flat_{gait}", "flat", "locomotion", gait)
    def factory(seed: int | None = None, **overrides: Any) -> LocoEnvironment:
        config = override_config(default_locomotion_config(gait), overrides)
        return _environment(Locomotion(A1(), Flat(), config), seed)

    factory.__doc__ = f"The paper's CPG-guided task with a {gait} reference on flat ground."


for _gait in ("trot", "walk", "pace", "bound"):
    _register_flat_gait(_gait)


TERRAINS: dict[str, type[SingleTerrain]] = {
    arena.TERRAIN_NAME: arena for arena in (Platforms, Hurdles, Heightfield, Stairs)}
"""Terrain name -> its single-terrain arena."""


def terrain_arena(name: str, config: TerrainConfig, height_m: float | None) -> SingleTerrain:
    """The `name` arena of `config`, every obstacle `height_m` high when given (a heightfield's
    compile-time elevation_m raised to hold it)."""
    if height_m is not None:
        if name == "heightfield":
            config = dataclasses.replace(config, elevation_m=max(config.elevation_m, height_m))
        config = KINDS[name].with_height(config, height_m)
    return TERRAINS[name](config)


def _register_terrain(name: str) -> None:
    config_cls = KINDS[name].config_type

    @register("a1", f"{name}_trot", "terrain", "locomotion", "trot", name)
    def factory(seed: int | None = None, *, height: float | None = None,
                terrain_config=None, **overrides: Any) -> LocoEnvironment:
        terrain = terrain_config if terrain_config is not None else config_cls()
        if not isinstance(terrain, config_cls):
            raise TypeError(f"terrain_config must be a {config_cls.__name__}, got {terrain!r}")
        if height is not None and not (isinstance(height, (int, float)) and height > 0):
            raise ValueError(f"height must be a positive number of metres, got {height!r}")
        config = override_config(default_locomotion_config("trot"), overrides)
        return _environment(Locomotion(A1(), terrain_arena(name, terrain, height), config), seed)

    factory.__doc__ = (f"The paper's trot task over {name}; `height` (m) fixes the obstacle "
                       f"height (evaluation), `terrain_config` replaces the {config_cls.__name__}.")


for _terrain in TERRAINS:
    _register_terrain(_terrain)


def _terrain_configs(terrains: Sequence[str], given: Mapping[str, Any]) -> dict[str, Any]:
    """MixedTerrain keyword arguments from {terrain: config or mapping of its fields}."""
    unknown = set(given) - set(terrains)
    if unknown:
        raise ValueError(f"terrain_configs names {sorted(unknown)}, not among the curriculum's "
                         f"terrains {tuple(terrains)}")
    types = {name: KINDS[name].config_type for name in given}
    return {name: value if isinstance(value, types[name])
            else override_config(types[name](), value) for name, value in given.items()}


@register("a1", "curriculum_trot", "terrain", "locomotion", "trot", "training")
def curriculum_trot(seed: int | None = None, *,
                    curriculum: CurriculumConfig | Mapping | None = None,
                    terrain_configs: Mapping[str, Any] | None = None,
                    **overrides: Any) -> LocoEnvironment:
    """The paper's training task: platforms and stairs of 2/5/7 cm by the curriculum.
    `curriculum` and `terrain_configs` entries are configs or mappings of fields to override."""
    if curriculum is None or isinstance(curriculum, Mapping):
        curriculum = override_config(CurriculumConfig(), curriculum or {})
    if not isinstance(curriculum, CurriculumConfig):
        raise TypeError(f"curriculum must be a CurriculumConfig or a mapping of its fields, "
                        f"got {curriculum!r}")
    config = override_config(default_locomotion_config("trot"), overrides)
    arena = MixedTerrain(curriculum.terrains, selection_fn=None,
                         **_terrain_configs(curriculum.terrains, terrain_configs or {}))
    return _environment(CurriculumLocomotion(A1(), arena, config, Curriculum(curriculum)), seed)


@register("a1", "mixed_trot", "terrain", "locomotion", "trot")
def mixed_trot(seed: int | None = None, **overrides: Any) -> LocoEnvironment:
    """One of platforms, hurdles, heightfield or stairs per episode, at their default heights."""
    config = override_config(default_locomotion_config("trot"), overrides)
    return _environment(Locomotion(A1(), MixedTerrain(), config), seed)
