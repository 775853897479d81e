"""The project's targets for a trained trot policy, checked against an evaluation's metrics.

    python -m agents.evaluation.targets runs/eval/metrics.json [--against OTHER.json]

Prints, per target, the paper's value, our bound, the `metrics.json` (or shipped manifest)
value and whether it is met; `--against` adds a second evaluation and the targets it meets that
the first does not (a replacement for a shipped policy must keep every target it meets).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from agents.evaluation.report import markdown_table, provenance_records
from loco_suite.provenance import changed_software

Metrics = Mapping[str, Any]
"""{experiment: result} with each result's "metrics", as `agents.evaluate` writes them."""


@dataclass(frozen=True)
class Target:
    """One bound on one number of an evaluation: `read(metrics)` must be >= (or <=) `bound`;
    a success rate's 95 % interval (`read_interval`) tells a miss by a seed from a real one."""

    name: str
    paper: str
    bound: float
    read: Callable[[Metrics], float]
    at_least: bool = True
    unit: str = ""
    read_interval: Callable[[Metrics], Sequence[float]] | None = None

    def interval(self, metrics: Metrics) -> tuple[float, float] | None:
        """The value's (low, high) 95 % interval, or None where there is none."""
        if self.read_interval is None:
            return None
        try:
            low, high = (float(v) for v in self.read_interval(metrics))
        except (KeyError, TypeError, ValueError):
            return None
        return low, high

    def value(self, metrics: Metrics) -> float | None:
        """The number this target reads, or None where the evaluation lacks it."""
        try:
            return float(self.read(metrics))
        except (KeyError, TypeError, ValueError):
            return None

    def met(self, metrics: Metrics) -> bool | None:
        value = self.value(metrics)
        if value is None:
            return None
        return value >= self.bound if self.at_least else value <= self.bound


def _metric(experiment: str, *path: str) -> Callable[[Metrics], float]:
    def read(metrics: Metrics) -> float:
        value = metrics[experiment]["metrics"]
        for key in path:
            value = value[key]
        return value
    return read


def _frequency_error(frequency: str, commanded_hz: float) -> Callable[[Metrics], float]:
    """The largest relative error of the four feet's measured stance frequency."""
    def read(metrics: Metrics) -> float:
        measured = metrics["gait_tracking"]["metrics"][frequency]["gait_frequency_hz_per_foot"]
        return max(abs(hz - commanded_hz) / commanded_hz for hz in measured)
    return read


TARGETS: tuple[Target, ...] = (
    Target("flat 2.0 Hz / 0.6 m/s Hamming similarity", "~0.8", 0.90,
           _metric("gait_tracking", "2.0Hz", "hamming")),
    Target("flat 2.0 Hz / 0.6 m/s forward-velocity RMSE", "0.10", 0.10,
           _metric("velocity_tracking", "2.0Hz_0.6mps", "rmse_mps"), at_least=False,
           unit="m/s"),
    *(Target(f"stance frequency error at {hz} Hz (worst foot)", "tracked", 0.03,
             _frequency_error(f"{hz}Hz", hz), at_least=False)
      for hz in (1.5, 2.0, 2.5)),
    *(Target(f"success, scheduled transitions: {terrain}", "100 %", 1.0,
             _metric("transitions", terrain, "success_rate"),
             read_interval=_metric("transitions", terrain, "success_interval"))
      for terrain in ("platforms", "hurdles", "heightfield", "stairs")),
    *(Target(f"success with thrown objects: {terrain}", f"{bound * 100:.0f} %", bound,
             _metric("robustness", terrain, "success_rate"),
             read_interval=_metric("robustness", terrain, "success_interval"))
      for terrain, bound in (("platforms", 0.85), ("hurdles", 1.0), ("heightfield", 0.9))),
    *(Target(f"largest {terrain} height crossed", f"{bound * 100:.0f} cm", bound,
             _metric("terrain_limits", terrain, "limit_m"), unit="m")
      for terrain, bound in (("platforms", 0.11), ("hurdles", 0.11), ("stairs", 0.09),
                             ("heightfield", 0.08))),
    Target("10x sensor noise: velocity RMSE", "0.12", 0.12,
           _metric("noise", "10x", "velocity_rmse_mps"), at_least=False, unit="m/s"),
    Target("10x sensor noise: Hamming similarity", "0.83", 0.83,
           _metric("noise", "10x", "hamming")),
)
"""Issue #8's table (README "Results"), one row per number."""


def _worst_case(*keys: str, worst: Callable = max) -> Callable[[Metrics], float]:
    """The worst value of `keys` over every case of the `dynamics` experiment."""
    def read(metrics: Metrics) -> float:
        cases = metrics["dynamics"]["metrics"].values()
        return worst(m[key] for m in cases for key in keys if m.get(key) is not None)
    return read


DYNAMICS_TARGETS: tuple[Target, ...] = (
    Target("worst flat Hamming similarity over the dynamics cases", "-", 0.88,
           _worst_case("hamming", worst=min)),
    Target("worst flat velocity RMSE over the dynamics cases", "-", 0.10,
           _worst_case("velocity_rmse_mps"), at_least=False, unit="m/s"),
    Target("worst terrain-course fall rate over the dynamics cases", "-", 0.0,
           _worst_case("course_fall_rate"), at_least=False),
    Target("largest joint-range excursion, flat and courses", "-", 0.005,
           _worst_case("q_violation_rad", "course_q_violation_rad"), at_least=False,
           unit="rad"),
)
"""The sim-to-real bounds a randomised policy holds under every `dynamics` case."""


def evaluation_of(document: Mapping[str, Any]) -> Metrics:
    """The evaluation in a `metrics.json` or in a shipped `manifest.json`."""
    evaluation = document.get("evaluation", document)
    if not isinstance(evaluation, Mapping):
        raise ValueError("no evaluation in this document (a manifest shipped without --metrics?)")
    return evaluation


def targets_met(metrics: Metrics, targets: Sequence[Target] = TARGETS) -> dict[str, bool]:
    """Target name -> met, for the targets `metrics` can show (others are left out)."""
    return {t.name: bool(t.met(metrics)) for t in targets if t.value(metrics) is not None}


def lost_targets(candidate: Metrics, incumbent: Metrics,
                 targets: Sequence[Target] = TARGETS) -> list[str]:
    """Names of the targets `incumbent` meets and `candidate` does not (or cannot show)."""
    return [t.name for t in targets if t.met(incumbent) and not t.met(candidate)]


def _cell(target: Target, metrics: Metrics) -> str:
    value = target.value(metrics)
    if value is None:
        return "-"
    interval = target.interval(metrics)
    shown = f"{value:.4g}"
    if interval is not None:
        shown += f" [{interval[0]:.2f}, {interval[1]:.2f}]"
    if target.met(metrics):
        return shown
    if interval is not None and interval[0] <= target.bound <= interval[1]:
        return f"{shown} (missed; the bound is within the 95 % interval)"
    return f"{shown} (missed)"


def render(metrics: Metrics, against: Metrics | None = None,
           targets: Sequence[Target] = TARGETS) -> str:
    """A Markdown table of the targets, ours (and `against`'s) values and misses."""
    header = ["target", "paper", "bound", "ours"] + (["against"] if against is not None else [])
    rows = []
    for target in targets:
        bound = f"{'>=' if target.at_least else '<='} {target.bound:g} {target.unit}".strip()
        rows.append([target.name, target.paper, bound, _cell(target, metrics)]
                    + ([_cell(target, against)] if against is not None else []))
    met = sum(bool(t.met(metrics)) for t in targets)
    lines = markdown_table(header, rows) + [f"met: {met} of {len(targets)}"]
    if against is not None:
        lost = lost_targets(metrics, against, targets)
        lines.append("targets `against` meets and ours does not: " + (", ".join(lost) or "none"))
    return "\n".join(lines)


def software_of(metrics: Metrics) -> dict[str, str] | None:
    """The library versions an evaluation recorded (its first experiment's; None if none)."""
    records = provenance_records(metrics)
    return dict(records[0]["software"]) if records else None


def software_note(metrics: Metrics, against: Metrics) -> str | None:
    """A warning when the two evaluations ran on different library versions (chaotic episodes:
    success rates then move by a few seeds)."""
    ours, theirs = software_of(metrics), software_of(against)
    if ours is None and theirs is None:
        return None
    if ours is None or theirs is None:
        missing = "this evaluation" if ours is None else "`against`"
        return (f"note: {missing} records no library versions; success rates can move by a "
                f"few seeds on other software")
    changed = changed_software(ours, theirs)
    if not changed:
        return None
    listed = ", ".join(f"{name} {a} (against: {b})" for name, (a, b) in changed.items())
    return (f"note: measured on other library versions than `against`: {listed}; "
            f"success rates can move by a few seeds from that alone")


def _load(path: str) -> Metrics:
    with open(path) as f:
        return evaluation_of(json.load(f))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("metrics", help="metrics.json of agents.evaluate, or a manifest.json")
    parser.add_argument("--against", default=None, help="a second one to compare with")
    args = parser.parse_args()
    metrics = _load(args.metrics)
    against = None if args.against is None else _load(args.against)
    print(render(metrics, against))
    if any(t.value(metrics) is not None for t in DYNAMICS_TARGETS):
        print("\nUnder randomised dynamics, sensors and latency (`dynamics`):\n")
        print(render(metrics, against, DYNAMICS_TARGETS))
    note = None if against is None else software_note(metrics, against)
    if note is not None:
        print(note)


if __name__ == "__main__":
    main()
