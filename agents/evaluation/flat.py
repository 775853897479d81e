"""Experiments on flat ground: gait tracking, velocity tracking, sensor noise (paper Sec. IV-B
and its noise table). Metric definitions: :mod:`agents.evaluation.metrics`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from agents.evaluation.common import (
    ExperimentConfig,
    frequency_label,
    make_result,
    run_cases,
    velocity_cell_label,
)
from agents.evaluation.metrics import (
    gait_summary,
    heading_summary,
    nanmean,
    outcome_summary,
    rounded,
    velocity_summary,
)
from agents.evaluation.runner import Runner


@dataclass(frozen=True)
class GaitTrackingConfig(ExperimentConfig):
    """Paper Fig. "gait imitation": 1.5, 2.0, 2.5 Hz at 0.6 m/s on flat ground, 1000 steps."""

    frequencies_hz: tuple[float, ...] = (1.5, 2.0, 2.5)
    speed_mps: float = 0.6
    episode_steps: int = 1000
    plot_window_s: float = 3.0


def gait_tracking(config: GaitTrackingConfig, runner: Runner) -> dict[str, Any]:
    """Hamming similarity per foot and frequency, and the front-right foot's contact phases."""
    groups = run_cases(config, runner, "gait_tracking", {
        frequency_label(f): {"frequency_hz": f, "speed_mps": config.speed_mps,
                             "episode_steps": config.episode_steps}
        for f in config.frequencies_hz})
    metrics: dict[str, Any] = {}
    series: dict[str, Any] = {}
    for label, group in groups.items():
        metrics[label] = {**gait_summary(group), **heading_summary(group),
                          **outcome_summary(group)}
        first = group[0]
        start = min(first.settle_steps, first.steps)
        stop = min(start + int(round(config.plot_window_s / first.dt)), first.steps)
        window = slice(start, stop)
        series[label] = {
            "t_s": rounded([k * first.dt for k in range(start, stop)]),
            "ref": rounded(first.ref[window, 0]),
            "contact": rounded(first.contact[window, 0]),
            "ground_fraction": rounded(first.ground_fraction[window, 0]),
        }
    metrics["hamming"] = nanmean([m["hamming"] for m in metrics.values()])
    return make_result("gait_tracking", config, groups, metrics, series)


@dataclass(frozen=True)
class VelocityTrackingConfig(ExperimentConfig):
    """Paper Fig. "traveling velocities": 1.5-3.0 Hz x 0.4-1.0 m/s, 20 seeds, 1000 steps."""

    frequencies_hz: tuple[float, ...] = (1.5, 2.0, 2.5, 3.0)
    speeds_mps: tuple[float, ...] = (0.4, 0.6, 0.8, 1.0)
    episode_steps: int = 1000

    quick_overrides = {"frequencies_hz": (1.5, 3.0), "speeds_mps": (0.4, 1.0)}


def velocity_tracking(config: VelocityTrackingConfig, runner: Runner) -> dict[str, Any]:
    """Measured forward velocities against the commanded speed for every (frequency, speed)."""
    groups = run_cases(config, runner, "velocity_tracking", {
        (f, v): {"frequency_hz": f, "speed_mps": v, "episode_steps": config.episode_steps}
        for f in config.frequencies_hz for v in config.speeds_mps})
    metrics: dict[str, Any] = {
        velocity_cell_label(f, v): {
            "frequency_hz": f, "speed_mps": v, **velocity_summary(group),
            **heading_summary(group), "fall_rate": outcome_summary(group)["fall_rate"]}
        for (f, v), group in groups.items()}
    metrics["rmse_mps"] = nanmean([m["rmse_mps"] for m in metrics.values()])
    return make_result("velocity_tracking", config, groups, metrics, {})


@dataclass(frozen=True)
class SensorNoiseConfig(ExperimentConfig):
    """Paper's noise table: 1x, 5x, 10x, 25x the nominal sensor noise on flat ground, at
    2.0 Hz / 0.6 m/s (our choice: the paper gives no command for it)."""

    noise_scales: tuple[float, ...] = (1.0, 5.0, 10.0, 25.0)
    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    episode_steps: int = 1000

    quick_overrides = {"noise_scales": (1.0, 25.0)}


def noise(config: SensorNoiseConfig, runner: Runner) -> dict[str, Any]:
    """Velocity RMSE and Hamming similarity at each noise level."""
    groups = run_cases(config, runner, "noise", {
        scale: {"frequency_hz": config.frequency_hz, "speed_mps": config.speed_mps,
                "noise_scale": scale, "episode_steps": config.episode_steps}
        for scale in config.noise_scales})
    metrics: dict[str, Any] = {}
    for scale, group in groups.items():
        gait = gait_summary(group)
        metrics[f"{scale:g}x"] = {
            "noise_scale": scale,
            "velocity_rmse_mps": velocity_summary(group)["rmse_mps"],
            "hamming": gait["hamming"],
            "hamming_fractional": gait["hamming_fractional"],
            "fall_rate": outcome_summary(group)["fall_rate"],
        }
    return make_result("noise", config, groups, metrics, {})
