"""Carry out a recipe (`agents.recipes`): `python -m agents.train --recipe NAME --log-dir DIR`.

Stage `s` trains in `DIR/s` (and its average in `DIR/s_average`), seeded with the previous
stage's final checkpoint and `summary.json` (so samples and wall-clock add up), then continued
with `--resume`. Every step is idempotent: after a kill the same command skips the finished
stages and resumes the one it was in from its newest complete checkpoint. A recipe that
`continues` a shipped policy can start after that policy's stages (`--from-shipped`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil

import torch

from agents.average import average_run
from agents.checkpoints import WALL_CLOCK_KEY, atomic_torch_save, run_checkpoints
from agents.policy import PRETRAINED_DIR, RUN_SUMMARY, read_summary
from agents.recipes import Recipe, Stage, thawed
from agents.recipes.shipped import merged
from agents.train import train
from agents.train_config import TrainConfig
from agents.widen import widen_checkpoint, widen_rear_grid
from loco_suite.registry import override_config

STAGES_KEY = "stages"
"""summary.json (and a shipped manifest's `training_stages`): the record of each stage so far."""
FINISHED_FILE = "policy.onnx"
"""Written by `agents.train` once a run's final checkpoint is exported."""


def stage_config(recipe: Recipe, stage: Stage, task_overrides: dict | None = None,
                 **run_overrides) -> TrainConfig:
    """The `TrainConfig` of `stage`: the recipe's shared fields, the stage's, its PPO overrides,
    and the caller's (`task_overrides` merged into the task config, e.g. a physics timestep;
    `run_overrides` such as num_workers or device, None meaning unset)."""
    fields = {**thawed(recipe.train_kwargs), **thawed(stage.train_kwargs),
              **{k: v for k, v in run_overrides.items() if v is not None}}
    preset = fields.pop("preset", "fast")
    task_kwargs = merged(thawed(stage.task_kwargs), task_overrides or {})
    config = TrainConfig.from_preset(preset, iterations=stage.iterations,
                                     task_kwargs=thawed(task_kwargs, sequence=tuple),
                                     **fields)
    if stage.ppo:
        config = dataclasses.replace(config, ppo=override_config(config.ppo, thawed(stage.ppo)))
    return config


def is_finished(directory: str, iterations: int) -> bool:
    """Whether `directory` holds a run trained to `iterations` and exported."""
    return (read_summary(directory).get("iterations") == iterations
            and os.path.exists(os.path.join(directory, FINISHED_FILE))
            and os.path.exists(os.path.join(directory, f"model_{iterations - 1}.pt")))


def seed_stage(previous_dir: str, previous_iterations: int, stage: Stage, stage_dir: str) -> None:
    """Start `stage_dir` from the previous stage's final checkpoint (widened if the stage asks)
    and its summary; nothing if `stage_dir` already has a checkpoint of its own."""
    os.makedirs(stage_dir, exist_ok=True)
    if run_checkpoints(stage_dir):
        return
    name = f"model_{previous_iterations - 1}.pt"
    source = os.path.join(previous_dir, name)
    if not os.path.exists(source):
        raise FileNotFoundError(f"stage {stage.name} starts from {source}, which is missing: "
                                f"train the stage before it first")
    if os.path.exists(os.path.join(previous_dir, RUN_SUMMARY)):  # before the checkpoint: a kill
        shutil.copy2(os.path.join(previous_dir, RUN_SUMMARY), stage_dir)  # in between re-seeds
    checkpoint = torch.load(source, map_location="cpu", weights_only=False)
    if stage.widen == "rear":
        checkpoint = widen_checkpoint(checkpoint)
    elif stage.widen is not None:
        checkpoint = widen_rear_grid(checkpoint, stage.widen)
    atomic_torch_save(checkpoint, os.path.join(stage_dir, name))


def record_stage(directory: str, stage: Stage, recipe: Recipe) -> None:
    """Append `stage`'s record to `directory`'s summary.json (carried into the next stage)."""
    summary = read_summary(directory)
    record = {"stage": stage.name, "iterations": stage.iterations, "changes": stage.summary,
              "selection": stage.selection, "samples": summary.get("samples"),
              "wall_clock_s_total": summary.get("wall_clock_s_total")}
    if stage.widen:
        record["widened"] = stage.widen
    if stage.average:
        record["averaged_iterations"] = stage.average.iterations(stage.iterations - 1)
    earlier = [r for r in summary.get(STAGES_KEY, []) if r["stage"] != stage.name]
    summary.update({"recipe": recipe.name, STAGES_KEY: [*earlier, record]})
    with open(os.path.join(directory, RUN_SUMMARY), "w") as f:
        json.dump(summary, f, indent=2)


def run_stage(recipe: Recipe, stage: Stage, log_dir: str, config: TrainConfig,
              verbose: bool = False) -> str:
    """Train `stage` (and average it) in `log_dir`; returns the folder of its final checkpoint."""
    stage_dir = os.path.join(log_dir, stage.name)
    if not is_finished(stage_dir, stage.iterations):
        train(config, stage_dir, resume=bool(os.path.isdir(stage_dir)
                                             and run_checkpoints(stage_dir)), verbose=verbose)
    record_stage(stage_dir, stage, recipe)  # idempotent: also after a kill right after training
    if stage.average is None:
        return stage_dir
    average_dir = os.path.join(log_dir, stage.output_name)
    if not is_finished(average_dir, stage.iterations):
        if not (os.path.isdir(average_dir) and run_checkpoints(average_dir)):
            average_run(stage_dir, stage.average.iterations(stage.iterations - 1), average_dir)
        train(config, average_dir, resume=True, verbose=verbose)  # exports the average
    record_stage(average_dir, stage, recipe)
    return average_dir


def seed_from_shipped(recipe: Recipe, log_dir: str) -> tuple[str, int, int]:
    """`recipe`'s stages that its `continues` policy trained, finished in `log_dir` by that
    policy: its checkpoint and export as their last one's, with its samples, wall-clock and
    stage records. Returns (that folder, its iterations, the number of stages)."""
    if recipe.continues is None:
        raise ValueError(f"recipe {recipe.name} continues no shipped policy; --from-shipped "
                         f"needs one that does")
    policy_dir = os.path.join(PRETRAINED_DIR, recipe.continues)
    with open(os.path.join(policy_dir, "manifest.json")) as f:
        manifest = json.load(f)
    trained = [(s["stage"], s["iterations"]) for s in manifest["training_stages"]]
    if trained != [(s.name, s.iterations) for s in recipe.stages[:len(trained)]]:
        raise ValueError(f"{policy_dir} was trained by stages {trained}, which do not begin "
                         f"recipe {recipe.name}")
    last = recipe.stages[len(trained) - 1]
    folder = os.path.join(log_dir, last.output_name)
    if not is_finished(folder, last.iterations):
        os.makedirs(folder, exist_ok=True)
        shutil.copy2(os.path.join(policy_dir, FINISHED_FILE), folder)
        shutil.copy2(os.path.join(policy_dir, "checkpoint.pt"),
                     os.path.join(folder, f"model_{last.iterations - 1}.pt"))
        with open(os.path.join(folder, RUN_SUMMARY), "w") as f:
            json.dump({"iterations": last.iterations, "samples": manifest["samples"],
                       WALL_CLOCK_KEY: manifest["wall_clock_s"], "recipe": manifest["recipe"],
                       STAGES_KEY: manifest["training_stages"], "continued": policy_dir}, f,
                      indent=2)
    return folder, last.iterations, len(trained)


def run_recipe(recipe: Recipe, log_dir: str, task_overrides: dict | None = None,
               verbose: bool = False, from_shipped: bool = False, **run_overrides) -> list[dict]:
    """Run every stage of `recipe` under `log_dir` (module doc), or those after its
    `continues` policy's with `from_shipped`; returns the stage records."""
    previous: tuple[str, int] | None = None
    stages = recipe.stages
    if from_shipped:
        folder, iterations, done = seed_from_shipped(recipe, log_dir)
        previous, stages = (folder, iterations), recipe.stages[done:]
    for stage in stages:
        if previous is not None:
            seed_stage(*previous, stage, os.path.join(log_dir, stage.name))
        config = stage_config(recipe, stage, task_overrides, **run_overrides)
        previous = (run_stage(recipe, stage, log_dir, config, verbose), stage.iterations)
        print(f"recipe {recipe.name}: {stage.name} done ({previous[0]})", flush=True)
    return read_summary(previous[0]).get(STAGES_KEY, []) if previous else []


def describe(recipes: dict[str, Recipe]) -> str:
    """The `--list-recipes` text: each recipe, its stages and their final iterations."""
    lines = []
    for recipe in recipes.values():
        shipped = f" -> agents/pretrained/{recipe.ships}" if recipe.ships else ""
        lines.append(f"{recipe.name}{shipped}: {recipe.description}")
        for stage in recipe.stages:
            lines.append(f"  {stage.name:<8} to {stage.iterations:>6} it, {stage.selection:<8} "
                         f"{stage.summary}")
    return "\n".join(lines)
