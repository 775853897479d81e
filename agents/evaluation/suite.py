"""The experiment registry (in the issue's order) and running a selection of it."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from agents.evaluation import plots
from agents.evaluation.common import ExperimentConfig
from agents.evaluation.dynamics import DynamicsConfig, dynamics
from agents.evaluation.flat import (
    GaitTrackingConfig,
    SensorNoiseConfig,
    VelocityTrackingConfig,
    gait_tracking,
    noise,
    velocity_tracking,
)
from agents.evaluation.limits import TerrainLimitsConfig, terrain_limits
from agents.evaluation.runner import Runner
from agents.evaluation.terrain import (
    PerceptionAblationConfig,
    RobustnessConfig,
    TransitionsConfig,
    perception_ablation,
    robustness,
    transitions,
)

Result = dict[str, Any]


@dataclass(frozen=True)
class Experiment:
    """An experiment: its config class (defaults = the paper's protocol), run and plot."""

    config_cls: type[ExperimentConfig]
    run: Callable[[Any, Runner], Result]
    plot: Callable[[Result, str], list[str]]


EXPERIMENTS: dict[str, Experiment] = {
    "gait_tracking": Experiment(GaitTrackingConfig, gait_tracking, plots.plot_gait_tracking),
    "velocity_tracking": Experiment(VelocityTrackingConfig, velocity_tracking,
                                    plots.plot_velocity_tracking),
    "transitions": Experiment(TransitionsConfig, transitions, plots.plot_transitions),
    "perception_ablation": Experiment(PerceptionAblationConfig, perception_ablation,
                                      plots.plot_perception_ablation),
    "robustness": Experiment(RobustnessConfig, robustness, plots.plot_robustness),
    "noise": Experiment(SensorNoiseConfig, noise, plots.plot_noise),
    "terrain_limits": Experiment(TerrainLimitsConfig, terrain_limits, plots.plot_terrain_limits),
    "dynamics": Experiment(DynamicsConfig, dynamics, plots.plot_dynamics),
}


def run_experiments(configs: Mapping[str, ExperimentConfig], runner: Runner,
                    meta: Mapping[str, Any] | None = None,
                    on_done: Callable[[str, Result], None] | None = None
                    ) -> dict[str, Result]:
    """Run each named config's experiment in turn, with ``meta`` and its wall time (s) under
    "meta", calling ``on_done(name, result)`` as each finishes."""
    results: dict[str, Result] = {}
    for name, config in configs.items():
        start = time.perf_counter()
        result = EXPERIMENTS[name].run(config, runner)
        result["meta"] = {**(meta or {}), "wall_s": round(time.perf_counter() - start, 1)}
        results[name] = result
        if on_done is not None:
            on_done(name, result)
    return results


def default_configs(names: Iterable[str], quick: bool = False) -> dict[str, ExperimentConfig]:
    """The paper-protocol config of each experiment, or its quick version."""
    configs = {name: EXPERIMENTS[name].config_cls() for name in names}
    return {name: c.quick() for name, c in configs.items()} if quick else configs
