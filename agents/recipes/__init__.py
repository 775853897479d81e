"""Training recipes as data: the shipped policies' stage lists, run by `agents.train --recipe`.

    python -m agents.train --list-recipes
    python -m agents.train --recipe trot_rear --log-dir runs/trot   # resumable: run it again

A recipe is a sequence of `Stage`s on one task. Each stage continues the previous stage's
final checkpoint (optimiser and curriculum kept unless it is widened), trains to a cumulative
iteration count, and may end in a weight average of its last checkpoints. `agents.recipes.run`
carries them out; `docs/training.md` says how each was found.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

SELECTIONS = ("last", "held_out", "average")
"""How a stage's final checkpoint was chosen: its last iteration; an iteration count fixed by
`agents.select` on held-out seeds (the recipe trains to it); or an `Average` of its last ones."""


@dataclass(frozen=True)
class Average:
    """The stage ships the weight average (`agents.average`) of its checkpoints from
    `first_iteration` to its last, every `every_iterations`."""

    first_iteration: int
    every_iterations: int = 25

    def iterations(self, last_iteration: int) -> list[int]:
        """The checkpoints averaged for a stage whose last checkpoint is `last_iteration`."""
        if not 0 <= self.first_iteration <= last_iteration:
            raise ValueError(f"average from {self.first_iteration} is not within the stage's "
                             f"checkpoints (last {last_iteration})")
        return list(range(self.first_iteration, last_iteration + 1, self.every_iterations))


@dataclass(frozen=True)
class Stage:
    """One PPO stage of a recipe.

    `iterations` is cumulative (the stage ends with `model_<iterations - 1>.pt`). `task_kwargs`
    are the task's config overrides and `train_kwargs` the `TrainConfig` fields this stage sets
    beyond the recipe's; `ppo` overrides the preset's PPO settings. `widen` gives the previous
    stage's checkpoint zero-weight inputs first (`agents.widen`: "rear" adds the 8 x 8 rear
    grid, a `REAR_RAY_GRIDS` name carries that grid over to it), with a fresh Adam state.
    """

    name: str
    iterations: int
    task_kwargs: MappingProxyType
    summary: str
    train_kwargs: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    ppo: MappingProxyType = field(default_factory=lambda: MappingProxyType({}))
    widen: str | None = None
    selection: Literal["last", "held_out", "average"] = "last"
    average: Average | None = None

    def __post_init__(self) -> None:
        if self.selection not in SELECTIONS:
            raise ValueError(f"stage {self.name}: selection must be one of {SELECTIONS}, "
                             f"got {self.selection!r}")
        if (self.selection == "average") != (self.average is not None):
            raise ValueError(f"stage {self.name}: selection 'average' goes with an Average, "
                             f"and only it")
        if self.iterations < 1:
            raise ValueError(f"stage {self.name}: iterations must be >= 1")

    @property
    def output_name(self) -> str:
        """The folder of the stage's final checkpoint (its average's, if it has one)."""
        return f"{self.name}_average" if self.average else self.name


@dataclass(frozen=True)
class Recipe:
    """A named sequence of stages on one task, from a random policy; `train_kwargs` are the
    `TrainConfig` fields every stage shares, `ships` the `agents/pretrained/` policy it made."""

    name: str
    description: str
    stages: tuple[Stage, ...]
    train_kwargs: MappingProxyType
    ships: str | None = None
    continues: str | None = None
    """A shipped policy whose training (its manifest's `training_stages`) this recipe's first
    stages are: `--from-shipped` starts after them, from its checkpoint."""

    def __post_init__(self) -> None:
        names = [stage.name for stage in self.stages]
        if len(set(names)) != len(names):
            raise ValueError(f"recipe {self.name}: stage names repeat: {names}")
        counts = [stage.iterations for stage in self.stages]
        if counts != sorted(counts) or len(set(counts)) != len(counts):
            raise ValueError(f"recipe {self.name}: cumulative iterations must rise: {counts}")
        if self.stages and self.stages[0].widen:
            raise ValueError(f"recipe {self.name}: the first stage has nothing to widen")

    def stage(self, name: str) -> Stage:
        """The stage called `name`; ValueError naming the recipe's stages otherwise."""
        for stage in self.stages:
            if stage.name == name:
                return stage
        raise ValueError(f"recipe {self.name} has no stage {name!r}; its stages: "
                         f"{[s.name for s in self.stages]}")

    def until(self, name: str, new_name: str, description: str,
              ships: str | None = None) -> Recipe:
        """This recipe's stages up to and including `name`, as a recipe of its own."""
        last = self.stages.index(self.stage(name))
        return dataclasses.replace(self, name=new_name, description=description,
                                   stages=self.stages[:last + 1], ships=ships)


def frozen(mapping: dict) -> MappingProxyType:
    """A read-only view of `mapping` with its nested dicts read-only too (lists as tuples)."""
    return thawed(mapping, MappingProxyType, tuple)


def thawed(value: Any, mapping: type = dict, sequence: type = list) -> Any:
    """Plain dicts and lists again, for JSON and for the task's config overrides; other
    `mapping` and `sequence` types for `frozen` and for configs (which hold tuples)."""
    if isinstance(value, MappingProxyType | dict):
        return mapping({k: thawed(v, mapping, sequence) for k, v in value.items()})
    if isinstance(value, tuple | list):
        return sequence(thawed(v, mapping, sequence) for v in value)
    return value


def recipes() -> dict[str, Recipe]:
    """Every recipe by name (`agents.recipes.shipped`)."""
    from agents.recipes.shipped import RECIPES

    return dict(RECIPES)


def get_recipe(name: str) -> Recipe:
    """The recipe called `name`; ValueError naming the valid ones otherwise."""
    known = recipes()
    if name not in known:
        raise ValueError(f"unknown recipe {name!r}; valid recipes: {sorted(known)}")
    return known[name]
