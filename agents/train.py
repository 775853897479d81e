"""Train the paper's policy with rsl-rl PPO on all cores: `python -m agents.train`.

    python -m agents.train --task curriculum_trot --iterations 1500 --log-dir runs/trot
    python -m agents.train --log-dir runs/trot --resume          # continue a killed run
    python -m agents.train ... --wall-clock-budget-s 7200        # stop when the run's 2 h are up
    python -m agents.train --recipe trot_rear --log-dir runs/trot # a shipped policy's stages
    python -m agents.train --list-recipes
    tensorboard --logdir runs

Checkpoints (optimiser, normalisers, curriculum) are written atomically every `save_interval`
iterations; `--resume` continues the newest complete one. The final policy is exported to ONNX
(encoder included: it takes the raw 268-float observation); `--recipe` runs a recipe's stages.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import os
import time

os.environ.setdefault("GIT_PYTHON_REFRESH", "quiet")

import torch  # noqa: E402
from rsl_rl.runners import OnPolicyRunner  # noqa: E402

from agents import observation_groups  # noqa: E402
from agents.checkpoints import (  # noqa: E402
    OPTIMISER_KEY,
    WALL_CLOCK_KEY,
    atomic_torch_save,
    latest_checkpoint,
)
from agents.distributed import RankLayout, rank_layout  # noqa: E402
from agents.policy import RUN_SUMMARY, read_summary  # noqa: E402
from agents.progress import ProgressBar, WallClockBudgetReached  # noqa: E402
from agents.recipes import thawed  # noqa: E402
from agents.train_config import DISTRIBUTIONS, PRESETS, TrainConfig  # noqa: E402
from agents.vec_env import RslRlVecEnv  # noqa: E402
from loco_suite.provenance import provenance  # noqa: E402
from loco_suite.registry import override_config  # noqa: E402
from loco_suite.wrappers.batched import BatchedEnv, TaskFactory  # noqa: E402


class CheckpointingRunner(OnPolicyRunner):
    """OnPolicyRunner that saves atomically, with the curriculum, run config and wall-clock."""

    def __init__(self, env: RslRlVecEnv, train_cfg: dict, log_dir: str | None,
                 run_config: TrainConfig, device: str = "cpu") -> None:
        super().__init__(env, train_cfg, log_dir, device=device)
        self.run_config = run_config
        self.wall_clock_s_before = 0.0  # of the sessions before this one
        self.session_start_s = time.perf_counter()

    def wall_clock_s_total(self) -> float:
        return self.wall_clock_s_before + time.perf_counter() - self.session_start_s

    def save(self, path: str, infos: dict | None = None) -> None:
        saved = self.alg.save()
        saved["iter"] = self.current_learning_iteration
        curriculum = self.env.curriculum_state()
        saved["infos"] = {**(infos or {}), "run_config": dataclasses.asdict(self.run_config),
                          "curriculum": curriculum, WALL_CLOCK_KEY: self.wall_clock_s_total()}
        atomic_torch_save(saved, path)

    def load(self, path: str, load_cfg: dict | None = None, strict: bool = True,
             map_location: str | None = None) -> dict:
        if load_cfg is None and OPTIMISER_KEY not in torch.load(
                path, map_location="cpu", weights_only=False):
            # A shipped checkpoint (no optimiser): fine-tune with a fresh Adam state.
            load_cfg = {"actor": True, "critic": True, "optimizer": False, "iteration": True}
        try:
            infos = super().load(path, load_cfg, strict, map_location)
        except (RuntimeError, KeyError, EOFError, ValueError) as error:
            raise ValueError(f"checkpoint {path} cannot be loaded into this model: "
                             f"{type(error).__name__}: {error}") from error
        if infos and infos.get("curriculum") and self.env.curriculum_state() is not None:
            self.env.set_curriculum_state(infos["curriculum"])  # else: fine-tuning elsewhere
        return infos or {}


def export_and_verify(runner: CheckpointingRunner, env: RslRlVecEnv, log_dir: str,
                      steps: int = 8) -> float:
    """Exports policy.pt (TorchScript), policy.onnx and `TRAINED_TASK`; returns the largest
    difference of both from the policy's deterministic actions on recorded observations."""
    from agents.policy import TRAINED_TASK, Policy

    runner.export_policy_to_jit(log_dir, "policy.pt")
    runner.export_policy_to_onnx(log_dir, "policy.onnx")
    config = runner.run_config
    with open(os.path.join(log_dir, TRAINED_TASK), "w") as f:
        json.dump({"task": config.task, "task_kwargs": config.task_kwargs}, f, indent=2)
    policy = runner.get_inference_policy()
    recorded, expected = [], []
    with torch.inference_mode():
        obs = env.get_observations()
        for _ in range(steps):
            actions = policy(obs)
            recorded.append(obs["policy"].numpy().copy())
            expected.append(actions.numpy().copy())
            obs, *_ = env.step(actions)
    error = 0.0
    for name in ("policy.pt", "policy.onnx"):
        exported = Policy(os.path.join(log_dir, name))
        for batch, actions in zip(recorded, expected, strict=True):
            for row, action in zip(batch, actions, strict=True):
                error = max(error, float(abs(exported.vector(row) - action).max()))
    if error > 1e-4:
        raise RuntimeError(f"exported policies differ from the trained one by {error:g}")
    return error


def make_env(config: TrainConfig) -> RslRlVecEnv:
    batched = BatchedEnv(
        TaskFactory("a1", config.task, dict(config.task_kwargs)), config.num_envs,
        seed=config.seed, num_workers=config.num_workers,
        observation_fn=observation_groups.policy_and_privileged,
        info_fn=observation_groups.step_log,
        locomotion_batch=config.batched_stepping,
    )
    return RslRlVecEnv(batched, device=config.device)


def layout_for(config: TrainConfig) -> tuple[RankLayout, TrainConfig]:
    """This process's rank layout (agents.distributed) and the config it runs with."""
    layout = rank_layout(os.environ, os.cpu_count() or 1, seed=config.seed,
                         device=config.device, num_workers=config.num_workers,
                         cuda_device_count=torch.cuda.device_count())
    return layout, dataclasses.replace(config, seed=layout.seed, device=layout.device,
                                       num_workers=layout.num_workers)


def train(config: TrainConfig, log_dir: str, resume: bool = False, verbose: bool = False,
          wall_clock_budget_s: float | None = None) -> dict:
    """Runs (or resumes) training; returns a summary with samples and wall-clock. Stops after the
    iteration at which the run's total wall-clock (all sessions) reaches `wall_clock_budget_s`;
    under torchrun every rank trains its own envs and rank 0 writes files."""
    if wall_clock_budget_s is not None and not (math.isfinite(wall_clock_budget_s)
                                                and wall_clock_budget_s > 0.0):
        raise ValueError(f"wall_clock_budget_s must be finite and > 0 (or None), "
                         f"got {wall_clock_budget_s}")
    layout, config = layout_for(config)
    if wall_clock_budget_s is not None and layout.world_size > 1:
        raise ValueError("a wall-clock budget stops each rank by its own clock, and ranks "
                         "that stop at different iterations hang the gradient all-reduce; "
                         "under torchrun set --iterations instead")
    torch.manual_seed(config.seed)
    if layout.is_main:
        os.makedirs(log_dir, exist_ok=True)
    checkpoint = latest_checkpoint(log_dir) if resume else None
    if resume and checkpoint is None:
        raise FileNotFoundError(f"--resume: no checkpoint model_<it>.pt in {log_dir}")
    earlier = read_summary(log_dir) if checkpoint is not None else {}
    env = make_env(config)
    start = time.perf_counter()
    try:
        cfg = config.rsl_rl_cfg(run_name=os.path.basename(os.path.normpath(log_dir)))
        runner = CheckpointingRunner(env, copy.deepcopy(cfg),
                                     log_dir if layout.is_main else None, config,
                                     device=config.device)
        start_iteration, loaded_infos = 0, {}
        if checkpoint is not None:
            loaded_infos = runner.load(checkpoint)
            start_iteration = runner.current_learning_iteration + 1  # its iteration is complete
            # The checkpoint's clock outlives a killed session; the summary's adds the export.
            runner.wall_clock_s_before = max(loaded_infos.get(WALL_CLOCK_KEY, 0.0),
                                             earlier.get(WALL_CLOCK_KEY, 0.0))
        runner.session_start_s = start
        remaining = config.iterations - start_iteration
        if wall_clock_budget_s is not None and runner.wall_clock_s_before >= wall_clock_budget_s:
            remaining = 0  # spent in earlier sessions: finalise the checkpoint
        progress = ProgressBar(runner, max(remaining, 0), verbose, wall_clock_budget_s)
        try:
            if remaining > 0:  # else the checkpoint is the final model
                runner.current_learning_iteration = start_iteration
                runner.learn(remaining, init_at_random_ep_len=checkpoint is None)
        except WallClockBudgetReached:
            pass  # its iteration is complete; saved and exported below
        finally:
            progress.close()
        if not layout.is_main:
            return {"rank": layout.rank, "iterations": runner.current_learning_iteration + 1}
        final = os.path.join(log_dir, f"model_{runner.current_learning_iteration}.pt")
        # A finalised checkpoint keeps its infos (e.g. an average's); a trained one its own.
        runner.save(final, infos=loaded_infos if remaining <= 0 else None)
        export_error = export_and_verify(runner, env, log_dir)
    finally:
        env.close()
    iteration_samples = config.num_envs * config.num_steps_per_env * layout.world_size
    earlier_samples = start_iteration * iteration_samples
    if "samples" in earlier and "iterations" in earlier:  # iterations of a killed session
        earlier_samples = earlier["samples"] + (  # count at this session's rollout size
            start_iteration - earlier["iterations"]) * iteration_samples
    session_s = time.perf_counter() - start
    session_iterations = runner.current_learning_iteration + 1 - start_iteration
    summary = {
        "checkpoint": final,
        "iterations": runner.current_learning_iteration + 1,
        "samples": earlier_samples + session_iterations * iteration_samples,
        "wall_clock_s_this_session": session_s,
        WALL_CLOCK_KEY: runner.wall_clock_s_before + session_s,
        "resumed_from": checkpoint,
        "world_size": layout.world_size,
        "workers_per_rank": layout.num_workers,
        "export_max_abs_error": export_error,
        "provenance": provenance(),
    }
    if wall_clock_budget_s is not None:
        summary["wall_clock_budget_s"] = wall_clock_budget_s
    for key in ("recipe", "stages"):  # agents.recipes.run's record of the stages so far
        if key in earlier:
            summary[key] = earlier[key]
    with open(os.path.join(log_dir, RUN_SUMMARY), "w") as f:
        json.dump(summary, f, indent=2)
    return summary


RECIPE_SETS = ("task", "preset", "iterations", "num_envs", "seed", "save_interval", "ppo",
               "steps_per_env", "distribution", "mirror_loss_coef", "wall_clock_budget_s")
"""Options a recipe sets for each of its stages, so `--recipe` refuses them."""


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    """The command line; unset options stay None, so `--recipe` can tell what was passed."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    defaults = TrainConfig()
    parser.add_argument("--recipe", default=None,
                        help="run a whole recipe (agents.recipes), resumable; see --list-recipes")
    parser.add_argument("--list-recipes", action="store_true", help="name the recipes and exit")
    parser.add_argument("--from-shipped", action="store_true",
                        help="with --recipe: start after the stages of the shipped policy the "
                             "recipe continues, from its checkpoint")
    parser.add_argument("--task", default=None, help=f"default {defaults.task}")
    parser.add_argument("--preset", default=None, choices=sorted(PRESETS),
                        help=f"default {defaults.preset}")
    parser.add_argument("--iterations", type=int, default=None,
                        help=f"default {defaults.iterations}")
    parser.add_argument("--num-envs", type=int, default=None,
                        help="sub-envs (default: the preset's)")
    parser.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: one per core)")
    parser.add_argument("--seed", type=int, default=None, help=f"default {defaults.seed}")
    parser.add_argument("--device", default=None,
                        help="torch device for learning (default cpu; under torchrun: "
                             "cuda:LOCAL_RANK)")
    parser.add_argument("--save-interval", type=int, default=None,
                        help=f"default {defaults.save_interval}")
    parser.add_argument("--log-dir", default=None,
                        help="default runs/<task>, or runs/<recipe> with --recipe")
    parser.add_argument("--task-kwargs", type=json.loads, default=None,
                        help='task config overrides as JSON, e.g. {"speed_range_mps": [0.4, 1]} '
                             "(with --recipe: merged into every stage's)")
    parser.add_argument("--ppo", type=json.loads, default=None,
                        help='PPO overrides of the preset as JSON, e.g. {"entropy_coef": 0}')
    parser.add_argument("--steps-per-env", type=int, default=None,
                        help="rollout length per iteration (default: the preset's)")
    parser.add_argument("--distribution", default=None, choices=DISTRIBUTIONS,
                        help="action distribution (default: the preset's; fast: beta)")
    parser.add_argument("--mirror-loss-coef", type=float, default=None,
                        help="weight of the left-right mirror loss (default 0: none)")
    parser.add_argument("--step-envs-alone", action="store_true",
                        help="step every sub-env through composer, not as a LocomotionBatch")
    parser.add_argument("--resume", action="store_true",
                        help="continue the newest complete checkpoint in --log-dir")
    parser.add_argument("--wall-clock-budget-s", type=float, default=None,
                        help="stop after the iteration at which the run's total wall-clock "
                             "(earlier sessions included) reaches this many seconds, then "
                             "save and export (default: none; not under torchrun)")
    parser.add_argument("--verbose", action="store_true", help="rsl-rl's full console log")
    args = parser.parse_args(argv)
    if args.from_shipped and args.recipe is None:
        parser.error("--from-shipped goes with --recipe")
    if args.recipe is not None:
        passed = [f"--{name.replace('_', '-')}" for name in RECIPE_SETS
                  if getattr(args, name) is not None]
        if passed:
            parser.error(f"--recipe sets {passed} for each of its stages; drop them (a "
                         f"recipe takes --log-dir, --workers, --device, --task-kwargs, "
                         f"--step-envs-alone and --verbose)")
    return args


def main(argv: list[str] | None = None) -> None:
    args = parse_args(argv)
    if args.list_recipes or args.recipe is not None:
        from agents.recipes import get_recipe, recipes
        from agents.recipes.run import describe, run_recipe

        if args.list_recipes:
            print(describe(recipes()))
            return
        try:
            recipe = get_recipe(args.recipe)
        except ValueError as error:
            raise SystemExit(f"agents.train: error: {error}") from None
        stages = run_recipe(recipe, args.log_dir or os.path.join("runs", recipe.name),
                            task_overrides=args.task_kwargs, verbose=args.verbose,
                            from_shipped=args.from_shipped,
                            num_workers=args.workers, device=args.device,
                            batched_stepping=False if args.step_envs_alone else None)
        print(json.dumps({"recipe": recipe.name, "stages": stages}, indent=2))
        return
    config = TrainConfig.from_preset(args.preset or TrainConfig.preset, task=args.task,
                                     iterations=args.iterations, num_envs=args.num_envs,
                                     num_workers=args.workers, seed=args.seed,
                                     save_interval=args.save_interval, device=args.device,
                                     num_steps_per_env=args.steps_per_env,
                                     distribution=args.distribution,
                                     mirror_loss_coef=args.mirror_loss_coef,
                                     batched_stepping=False if args.step_envs_alone else None,
                                     task_kwargs=thawed(args.task_kwargs, sequence=tuple))
    if args.ppo:
        config = dataclasses.replace(config, ppo=override_config(config.ppo, args.ppo))
    log_dir = args.log_dir or os.path.join("runs", config.task)
    print(json.dumps(train(config, log_dir, args.resume, args.verbose,
                           args.wall_clock_budget_s), indent=2))


if __name__ == "__main__":
    main()
