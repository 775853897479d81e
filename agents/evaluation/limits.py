"""Terrain limits (paper Sec. V): the largest step, hurdle, stair and heightfield heights
crossed with >= 90 % success at 2.0 Hz / 0.6 m/s.

Per terrain, a grid of heights (3-15 cm, every obstacle of the course at that height) is tried
on the seeds; the bracket below the first failing height is bisected (all terrains in lockstep)
to 1 cm, and its lower end is the limit. Heights above the first grid failure are not searched.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.evaluation.common import ExperimentConfig, make_result, run_cases
from agents.evaluation.metrics import (
    FAILURE_MODES,
    failure_mode,
    front_foot_trapped,
    obstacles_crossed,
    rear_lag_s,
)
from agents.evaluation.runner import Runner
from agents.evaluation.terrain import TERRAIN_TASKS


@dataclass(frozen=True)
class TerrainLimitsConfig(ExperimentConfig):
    """Heights grid_m (m), then bisection to resolution_m; "platforms" are the paper's steps,
    a "stairs" height the rise of each step, a "heightfield" one the largest cell's."""

    terrains: tuple[str, ...] = ("platforms", "hurdles", "stairs", "heightfield")
    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    grid_m: tuple[float, ...] = (0.03, 0.06, 0.09, 0.12, 0.15)
    resolution_m: float = 0.01
    success_threshold: float = 0.9
    episode_steps: int | None = None

    quick_overrides = {"terrains": ("platforms", "hurdles"), "grid_m": (0.04, 0.1),
                       "resolution_m": 0.03}


def bracket(success_by_height: dict[float, float], grid_m: tuple[float, ...],
            threshold: float) -> tuple[float, float | None]:
    """(lo, hi): the first failing grid height (None if all pass) and the height before it
    (0.0 if the first fails)."""
    lo = 0.0
    for height in sorted(grid_m):
        if success_by_height[height] < threshold:
            return lo, height
        lo = height
    return lo, None


def terrain_limits(config: TerrainLimitsConfig, runner: Runner) -> dict[str, Any]:
    """Largest passing height per terrain: grid, then bisection of [lo, hi] in lockstep."""
    traces: dict[tuple[str, float], list] = {}  # every case's episodes, for the limits
    rates, failures, crossed, rear_lag, trapped = (
        {name: {} for name in config.terrains} for _ in range(5))  # terrain -> height -> value

    def evaluate(jobs: list[tuple[str, float]], desc: str) -> None:
        groups = run_cases(config, runner, desc, {
            (name, height): {"task": TERRAIN_TASKS[name], "height_m": height,
                             "frequency_hz": config.frequency_hz, "speed_mps": config.speed_mps,
                             "episode_steps": config.episode_steps} for name, height in jobs})
        traces.update(groups)
        for (name, height), group in groups.items():
            modes = [failure_mode(t) for t in group]
            rates[name][height] = modes.count(None) / len(group)
            failures[name][height] = {mode: round(modes.count(mode) / len(group), 6)
                                      for mode in FAILURE_MODES}
            crossed[name][height] = round(float(np.mean([obstacles_crossed(t)
                                                         for t in group])), 6)
            lags = [lag for lag in map(rear_lag_s, group) if not np.isnan(lag)]
            rear_lag[name][height] = round(float(np.median(lags)), 6) if lags else None
            trapped[name][height] = round(float(np.mean(list(map(front_foot_trapped, group)))),
                                          6)

    evaluate([(name, h) for name in config.terrains for h in config.grid_m],
             "terrain_limits grid")
    brackets = {name: bracket(rates[name], config.grid_m, config.success_threshold)
                for name in config.terrains}
    round_number = 0
    while True:
        open_brackets = {name: (lo, hi) for name, (lo, hi) in brackets.items()
                         if hi is not None and hi - lo > config.resolution_m + 1e-9}
        if not open_brackets:
            break
        round_number += 1
        mids = {name: round(0.5 * (lo + hi), 4) for name, (lo, hi) in open_brackets.items()}
        evaluate(list(mids.items()), f"terrain_limits bisection {round_number}")
        for name, mid in mids.items():
            lo, hi = brackets[name]
            passed = rates[name][mid] >= config.success_threshold
            brackets[name] = (mid, hi) if passed else (lo, mid)

    def by_height(values: dict[float, Any]) -> dict[str, Any]:
        return {f"{h:.3f}": v for h, v in sorted(values.items())}

    metrics = {
        name: {
            "limit_m": round(brackets[name][0], 4),
            "first_failure_m": brackets[name][1],
            "above_grid": brackets[name][1] is None,
            "success_by_height": {h: round(r, 6) for h, r in by_height(rates[name]).items()},
            "failures_by_height": by_height(failures[name]),
            "obstacles_crossed_by_height": by_height(crossed[name]),
            "rear_lag_s_by_height": by_height(rear_lag[name]),
            "front_trapped_by_height": by_height(trapped[name]),
        }
        for name in config.terrains
    }
    return make_result("terrain_limits", config, traces, metrics, {})
