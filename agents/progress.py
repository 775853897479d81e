"""One tqdm line per PPO iteration in place of rsl-rl's console block, and the run's wall-clock
budget checked after each (agents.train)."""

from __future__ import annotations

import contextlib
import io

from rsl_rl.runners import OnPolicyRunner


class WallClockBudgetReached(Exception):
    """Ends `learn` after the iteration that brought the run's wall-clock to its budget."""


class ProgressBar:
    """Replaces rsl-rl's per-iteration console block with one tqdm line (unless verbose); with
    `budget_s`, raises WallClockBudgetReached after the iteration whose log brings the run's
    total clock (`runner.wall_clock_s_total()`, earlier sessions included) to it."""

    def __init__(self, runner: OnPolicyRunner, total: int, verbose: bool,
                 budget_s: float | None = None) -> None:
        from tqdm import tqdm
        self._bar = tqdm(total=total, desc="PPO", unit="it")
        self._runner = runner
        self._log = runner.logger.log
        self._verbose = verbose
        self._budget_s = budget_s
        runner.logger.log = self

    def __call__(self, *args, **kwargs) -> None:
        logger = self._runner.logger
        hamming = [float(e["Metrics/hamming_similarity"]) for e in logger.ep_extras
                   if "Metrics/hamming_similarity" in e]
        with contextlib.redirect_stdout(io.StringIO()) if not self._verbose else \
                contextlib.nullcontext():
            self._log(*args, **kwargs)
        iteration_s = kwargs.get("collect_time", 0.0) + kwargs.get("learn_time", 0.0)
        samples = self._runner.cfg["num_steps_per_env"] * self._runner.env.num_envs
        postfix = {"samples": logger.tot_timesteps,
                   "samples/s": f"{samples / iteration_s:.0f}" if iteration_s else "-"}
        if hamming:
            postfix["hamming"] = f"{sum(hamming) / len(hamming):.3f}"
        if len(logger.rewbuffer):
            postfix["reward"] = f"{sum(logger.rewbuffer) / len(logger.rewbuffer):.2f}"
        level = self._runner.env.curriculum_state()
        if level:
            postfix["level"] = level["level"]
        self._bar.set_postfix(postfix)
        self._bar.update(1)
        if self._budget_s is not None and self._runner.wall_clock_s_total() >= self._budget_s:
            raise WallClockBudgetReached(f"the run's wall-clock reached {self._budget_s:g} s")

    def close(self) -> None:
        self._bar.close()
