"""What every experiment shares: its config's base class, running its cases (`run_cases`) and its
result, a JSON-ready dict of ``experiment``, ``config``, ``metrics``, ``limits`` and ``series``."""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

from agents.evaluation.metrics import limits_summary
from agents.evaluation.rollout import EpisodeSpec, Trace
from agents.evaluation.runner import Runner


@dataclass(frozen=True)
class ExperimentConfig:
    """`seeds` seeds from `first_seed` per setting, `settle_s` (s) before metrics and the steering
    time constant (s; None: each policy's own); subclasses' defaults are the paper's protocol."""

    seeds: int = 20
    first_seed: int = 0
    settle_s: float = 2.0
    steering_time_constant_s: float | None = None

    def seed_range(self) -> range:
        return range(self.first_seed, self.first_seed + self.seeds)

    quick_overrides: ClassVar[dict[str, Any]] = {}
    """What `quick` changes beyond the seeds, settling and episode length (smaller grids)."""

    def quick(self) -> ExperimentConfig:
        """A tiny version (2 seeds, 80-step episodes, a smaller grid) for smoke tests; every
        experiment's config has an `episode_steps`."""
        return dataclasses.replace(self, seeds=2, settle_s=1.0, episode_steps=80,
                                   **self.quick_overrides)


def run_cases(config: ExperimentConfig, runner: Runner, desc: str,
              cases: Mapping[Hashable, Mapping[str, Any]]) -> dict[Hashable, list[Trace]]:
    """Case -> its traces: each case's EpisodeSpec fields on the config's seeds, settling and
    steering, all cases run as one list (case-major)."""
    specs = [EpisodeSpec(seed=s, settle_s=config.settle_s,
                         steering_time_constant_s=config.steering_time_constant_s, **fields)
             for fields in cases.values() for s in config.seed_range()]
    traces = runner.run(specs, desc)
    n = config.seeds
    return {case: traces[i * n:(i + 1) * n] for i, case in enumerate(cases)}


def make_result(name: str, config: ExperimentConfig, groups: Mapping[Any, Sequence[Trace]],
                metrics: dict[str, Any], series: dict[str, Any]) -> dict[str, Any]:
    """The result dict of an experiment (module doc), its limits from the ``Trace.limits`` of
    every episode of ``run_cases``'s groups."""
    return {
        "experiment": name,
        "config": dataclasses.asdict(config),
        "metrics": metrics,
        "limits": limits_summary([t.limits for group in groups.values() for t in group]),
        "series": series,
    }


def frequency_label(frequency_hz: float) -> str:
    """A gait frequency's key in the metrics, e.g. "2.0Hz"."""
    return f"{frequency_hz:.1f}Hz"


def velocity_cell_label(frequency_hz: float, speed_mps: float) -> str:
    """A velocity_tracking cell's key in the metrics, e.g. "2.0Hz_0.6mps"."""
    return f"{frequency_label(frequency_hz)}_{speed_mps:.1f}mps"
