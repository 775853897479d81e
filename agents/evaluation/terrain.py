"""Experiments over terrain: gait transitions, the perception ablation and thrown objects
(paper Sec. IV-C/D). Metric definitions: :mod:`agents.evaluation.metrics`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from agents.evaluation.common import (
    ExperimentConfig,
    make_result,
    run_cases,
)
from agents.evaluation.metrics import (
    approach_clearance,
    gait_summary,
    lateral_recovery,
    nanmean,
    outcome_summary,
    rounded,
    success,
    velocity_summary,
)
from agents.evaluation.rollout import Trace
from agents.evaluation.runner import Runner
from loco_suite.arenas.terrain_configs import PlatformsConfig

TERRAIN_TASKS = {
    "platforms": "platforms_trot",
    "hurdles": "hurdles_trot",
    "heightfield": "heightfield_trot",
    "stairs": "stairs_trot",
}
"""Terrain name -> registered task; terrains take their default (paper figure) heights."""


def _course_series(traces: list[Trace]) -> dict[str, Any]:
    """x and forward velocity of every episode; command and contacts of the first."""
    first = traces[0]
    return {
        "obstacle_intervals": [list(i) for i in first.obstacle_intervals],
        "x": [rounded(t.x, 3) for t in traces],
        "vx": [rounded(t.vx, 3) for t in traces],
        "speed_cmd": rounded(first.speed_cmd, 3),
        "freq_cmd": rounded(first.freq_cmd, 3),
        "contact": [rounded(first.contact[:, j], 0) for j in range(4)],
        "ref": [rounded(first.ref[:, j], 0) for j in range(4)],
    }


def _crossing_time_s(trace: Trace) -> float:
    """Time (s) at which the base first got success_margin past the course end."""
    past = np.nonzero(trace.x >= trace.course_end_x_m + trace.spec.success_margin_m)[0]
    return float((past[0] + 1) * trace.dt) if past.size else float("nan")


@dataclass(frozen=True)
class TransitionsConfig(ExperimentConfig):
    """Paper Figs. "gait transition": 3.0 Hz / 0.8 m/s on flat ground, linearly reduced to
    2.0 Hz / 0.4 m/s over obstacles (the 0.5 m ramps of ``obstacle_slowdown_schedule``)."""

    terrains: tuple[str, ...] = ("platforms", "hurdles", "heightfield", "stairs")
    episode_steps: int | None = None


def transitions(config: TransitionsConfig, runner: Runner) -> dict[str, Any]:
    """Velocity and contacts over x under the scheduled command, and success, per terrain."""
    groups = run_cases(config, runner, "transitions", {
        name: {"task": TERRAIN_TASKS[name], "schedule": True,
               "episode_steps": config.episode_steps} for name in config.terrains})
    metrics: dict[str, Any] = {}
    series: dict[str, Any] = {}
    for name, group in groups.items():
        metrics[name] = {
            **outcome_summary(group),
            "velocity_rmse_mps": velocity_summary(group)["rmse_mps"],
            "hamming": gait_summary(group)["hamming"],
            "crossing_time_s": nanmean([_crossing_time_s(t) for t in group if success(t)]),
        }
        series[name] = _course_series(group)
    return make_result("transitions", config, groups, metrics, series)


@dataclass(frozen=True)
class PerceptionAblationConfig(ExperimentConfig):
    """Paper Fig. "perception": one 9 cm platform at x = 1.5-3.5 m, at 2.0 Hz / 0.6 m/s (our
    choice), crossed by the policy, the policy blinded and ``blind_policy`` (trained blind)."""

    height_m: float = 0.09
    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    blind_policy: str | None = None
    approach_m: float = 0.3
    episode_steps: int | None = None


def perception_ablation(config: PerceptionAblationConfig, runner: Runner) -> dict[str, Any]:
    """Success and front-foot clearance before a 9 cm platform with and without perception."""
    variants = {"perception": (True, None), "blind": (False, None)}
    if config.blind_policy is not None:
        variants["trained_blind"] = (False, config.blind_policy)
    terrain = PlatformsConfig(rises_m=(config.height_m,))
    groups = run_cases(config, runner, "perception_ablation", {
        name: {"task": "platforms_trot", "frequency_hz": config.frequency_hz,
               "speed_mps": config.speed_mps, "terrain_config": terrain,
               "perception": perception, "policy": policy,
               "episode_steps": config.episode_steps}
        for name, (perception, policy) in variants.items()})
    metrics: dict[str, Any] = {}
    first = groups["perception"][0]
    series: dict[str, Any] = {"obstacle_intervals": [list(i) for i in first.obstacle_intervals],
                              "height_m": config.height_m}
    for name, group in groups.items():
        metrics[name] = {
            **outcome_summary(group),
            "approach_clearance_m": nanmean([approach_clearance(t, config.approach_m)
                                             for t in group]),
        }
        series[name] = {"foot_x": rounded(group[0].foot_x[:, 0], 3),
                        "foot_z": rounded(group[0].foot_z[:, 0], 3),
                        "x": [rounded(t.x, 3) for t in group]}
    return make_result("perception_ablation", config, groups, metrics, series)


@dataclass(frozen=True)
class RobustnessConfig(ExperimentConfig):
    """Paper Fig. "thrown objects": the transitions' schedule, plus a 3 kg, 0.1 m cube thrown
    laterally at 10 m/s from 1 m away when the base is U(throw_before_m) before each obstacle
    (paper code: within 0.4 m before it); recovery measured over recovery_window_s."""

    terrains: tuple[str, ...] = ("platforms", "hurdles", "heightfield")
    throw_before_m: tuple[float, float] = (0.0, 0.4)
    recovery_window_s: float = 4.0
    recovery_tol_m: float = 0.1
    episode_steps: int | None = None

    quick_overrides = {"throw_before_m": (2.0, 2.0)}  # hits the standing robot


def robustness(config: RobustnessConfig, runner: Runner) -> dict[str, Any]:
    """Success under thrown cubes and lateral recovery, per terrain."""
    groups = run_cases(config, runner, "robustness", {
        name: {"task": TERRAIN_TASKS[name], "schedule": True,
               "throw_before_m": config.throw_before_m, "episode_steps": config.episode_steps}
        for name in config.terrains})
    metrics: dict[str, Any] = {}
    series: dict[str, Any] = {}
    for name, group in groups.items():
        impacts = [r for t in group for r in lateral_recovery(
            t.y, t.launch_steps, t.dt, config.recovery_window_s, config.recovery_tol_m)]
        metrics[name] = {
            **outcome_summary(group),
            "launches_mean": round(float(np.mean([len(t.launch_steps) for t in group])), 6),
            "peak_deviation_m": nanmean([r["peak_deviation_m"] for r in impacts]),
            "recovered_rate": nanmean([float(r["recovered"]) for r in impacts]),
            "recovery_time_s": nanmean([r["recovery_time_s"] for r in impacts]),
            "final_lateral_m": nanmean([abs(float(t.y[-1])) for t in group if t.steps]),
        }
        series[name] = {"obstacle_intervals": [list(i) for i in group[0].obstacle_intervals],
                        "x": [rounded(t.x, 3) for t in group],
                        "y": [rounded(t.y, 3) for t in group],
                        "launch_steps": [list(t.launch_steps) for t in group]}
    return make_result("robustness", config, groups, metrics, series)
