"""The `dynamics` experiment: flat ground and four terrain courses under each randomisation at
the edge of its range, 10 and 20 ms of latency and the motor's torque-speed envelope. Not in
the paper (its Sec. VI names randomisation as the way to a real robot); half-width options
draw within their box per seed."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from agents.evaluation.common import ExperimentConfig, make_result, run_cases
from agents.evaluation.metrics import gait_summary, outcome_summary, velocity_summary
from agents.evaluation.runner import Runner
from agents.evaluation.terrain import TERRAIN_TASKS

NOMINAL = "nominal"
ACTUATOR_CASE = "motor_envelope"
"""The case run with `LocomotionConfig.actuator` (the A1 motor's torque-speed envelope)."""

EDGE_CASES: dict[str, dict[str, Any]] = {
    NOMINAL: {},
    "friction_0.5x": {"friction_scale": (0.5, 0.5)},
    "friction_1.5x": {"friction_scale": (1.5, 1.5)},
    "payload_-1kg": {"trunk_added_mass_kg": (-1.0, -1.0)},
    "payload_+3kg": {"trunk_added_mass_kg": (3.0, 3.0)},
    "com_3cm": {"trunk_com_offset_m": 0.03},
    "link_mass_0.8x": {"link_mass_scale": (0.8, 0.8)},
    "link_mass_1.2x": {"link_mass_scale": (1.2, 1.2)},
    "motor_0.8x": {"motor_strength_scale": (0.8, 0.8)},
    "kp_0.8x": {"kp_scale": (0.8, 0.8)},
    "kp_1.2x": {"kp_scale": (1.2, 1.2)},
    "kd_0.8x": {"kd_scale": (0.8, 0.8)},
    "kd_1.2x": {"kd_scale": (1.2, 1.2)},
    "friction_loss_0.3Nm": {"joint_friction_loss_nm": (0.3, 0.3)},
    "armature_2x": {"armature_scale": (2.0, 2.0)},
    "imu_bias": {"imu_bias_rad": 0.05, "gyro_bias_radps": 0.2},
    "map_offset_drift": {"heightmap_offset_m": 0.02, "heightmap_drift_mps": 0.005},
    "map_holes_outliers": {"heightmap_hole_fraction": 0.05, "heightmap_outlier_fraction": 0.05},
    "obs_latency_10ms": {"observation_latency_steps": (10, 10)},
    "obs_latency_20ms": {"observation_latency_steps": (20, 20)},
    "action_latency_10ms": {"action_latency_steps": (10, 10)},
    "action_latency_20ms": {"action_latency_steps": (20, 20)},
    ACTUATOR_CASE: {},
}
"""Each case's `Randomization` fields (at the paper's 1 ms physics step, steps are ms)."""
COURSES: tuple[tuple[str, float | None], ...] = (
    ("platforms", None), ("hurdles", None), ("heightfield", None), ("stairs", 0.07))
"""(terrain, height m or None for the task's default) of each course a case runs."""


@dataclass(frozen=True)
class DynamicsConfig(ExperimentConfig):
    """Flat ground, 2.0 Hz / 0.6 m/s, one episode per seed and case."""

    cases: tuple[str, ...] = tuple(EDGE_CASES)
    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    episode_steps: int = 1000
    courses: tuple[tuple[str, float | None], ...] = COURSES
    """The terrain courses each case also runs (each sized to its course, ended past its end)."""

    def __post_init__(self) -> None:
        unknown = [case for case in self.cases if case not in EDGE_CASES]
        if unknown:
            raise ValueError(f"unknown dynamics cases {unknown}; valid: {tuple(EDGE_CASES)}")
        for course in self.courses:
            if (not isinstance(course, tuple | list) or len(course) != 2
                    or course[0] not in TERRAIN_TASKS):
                raise ValueError(f"each course must be (terrain, height_m or None) with a "
                                 f"terrain of {tuple(TERRAIN_TASKS)}, got {course!r}")

    quick_overrides = {"cases": (NOMINAL, "payload_+3kg", "obs_latency_20ms", ACTUATOR_CASE),
                       "courses": ()}


def dynamics(config: DynamicsConfig, runner: Runner) -> dict[str, Any]:
    """Hamming similarity, velocity RMSE, falls and joint excursion per case, flat and on course."""
    def fields(case: str, **where: Any) -> dict[str, Any]:
        return {"frequency_hz": config.frequency_hz, "speed_mps": config.speed_mps,
                "randomization": tuple(sorted(EDGE_CASES[case].items())),
                "actuator": case == ACTUATOR_CASE, **where}

    terrains = [terrain for terrain, _ in config.courses]
    names = [terrain if terrains.count(terrain) == 1 else f"{terrain} {height}"
             for terrain, height in config.courses]  # a terrain run at two heights: both
    groups = run_cases(config, runner, "dynamics", {
        **{(case, None): fields(case, episode_steps=config.episode_steps)
           for case in config.cases},
        **{(case, name): fields(case, task=TERRAIN_TASKS[terrain], height_m=height)
           for case in config.cases
           for name, (terrain, height) in zip(names, config.courses, strict=True)}})
    metrics: dict[str, Any] = {}
    for case in config.cases:
        group = groups[case, None]
        by_course = {name: groups[case, name] for name in names}
        course = [t for runs in by_course.values() for t in runs]
        gait = gait_summary(group)
        pooled = outcome_summary(course) if course else {}
        metrics[case] = {
            "hamming": gait["hamming"],
            "hamming_fractional": gait["hamming_fractional"],
            "velocity_rmse_mps": velocity_summary(group)["rmse_mps"],
            "fall_rate": outcome_summary(group)["fall_rate"],
            "q_violation_rad": max(t.limits["q_violation_rad"] for t in group),
            "course_success_rate": pooled.get("success_rate"),
            "course_fall_rate": pooled.get("fall_rate"),
            "course_q_violation_rad": (max(t.limits["q_violation_rad"] for t in course)
                                       if course else None),
            "courses": {name: {key: outcome_summary(runs)[key]
                               for key in ("success_rate", "fall_rate")}
                        for name, runs in by_course.items()},
            "randomization": {k: list(v) if isinstance(v, tuple) else v
                              for k, v in EDGE_CASES[case].items()},
        }
    return make_result("dynamics", config, groups, metrics, {})
