"""Episodes of the evaluation suite: what to run (EpisodeSpec), how one is recorded
(`EpisodeRecorder`) and what comes back (Trace); `episode_batch` runs them."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import loco_suite
from agents.evaluation.trajectory_metrics import within_limits
from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks.base import TimingConfig
from loco_suite.tasks.commands import (
    STEERING_TIME_CONSTANT_S,
    Command,
    ScheduledCommand,
    obstacle_slowdown_schedule,
)
from loco_suite.tasks.perturbations import ThrownObjectConfig, obstacle_triggers_x
from loco_suite.walkers.a1 import TORQUE_LIMIT_NM

PolicyFn = Callable[[Mapping[str, np.ndarray]], np.ndarray]
PolicyLike = str | PolicyFn
JOINT_SPEED_LIMIT_RADPS = 21.0
"""The A1 motors' no-load speed (shared/reference/a1_parameters.md); torque: TORQUE_LIMIT_NM."""
FLAT_EPISODE_STEPS = 1000
"""The paper's episode (25 s at 40 Hz), used where there is no course to cross."""
CONTROL_DT_S = TimingConfig().control_timestep_s
"""The paper's control period (s): the policy runs at 40 Hz."""


class ZeroPolicy:
    """Always the zero action: the robot holds the action offset pose (a do-nothing baseline)."""

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.zeros(12)


def load_policy(policy: PolicyLike) -> PolicyFn:
    """A callable policy from "zero", a path for :func:`agents.policy.load`, or a callable."""
    if callable(policy):
        return policy
    if policy == "zero":
        return ZeroPolicy()
    from agents.policy import load

    return load(policy)


@dataclass(frozen=True)
class EpisodeSpec:
    """One evaluation episode, built and run inside a worker; ``schedule``: the paper's obstacle
    slowdown command; ``throw_before_m`` = (low, high): a 3 kg cube per obstacle at
    x_start - U(low, high)."""

    task: str = "flat_trot"
    seed: int = 0
    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    schedule: bool = False
    height_m: float | None = None
    terrain_config: Any = None
    noise_scale: float = 1.0
    perception: bool = True
    throw_before_m: tuple[float, float] | None = None
    episode_steps: int | None = None
    stop_at_course_end: bool = True
    success_margin_m: float = 0.5
    time_slack: float = 1.25
    settle_s: float = 2.0
    policy: str | None = None
    """Overrides the Runner's policy for this episode (e.g. a policy trained blind)."""
    rear_heightmap: bool | str = False
    """Observe a rear heightmap (`LocomotionConfig.rear_heightmap`)."""
    steering_time_constant_s: float | None = None
    """`LocomotionConfig.steering_time_constant_s` (s); None: the policy's own, else the
    default."""
    randomization: tuple[tuple[str, Any], ...] = ()
    """`LocomotionConfig.randomization` fields as (name, value) pairs (empty: off)."""
    actuator: bool = False
    """Run with the A1 motor's torque-speed envelope (`LocomotionConfig.actuator`)."""
    actions: tuple[tuple[str, Any], ...] | None = None
    """`ActionConfig` fields as (name, value) pairs; None: the policy's own, else defaults."""
    kp_nm_per_rad: tuple[float, ...] | None = None
    """`LocomotionConfig.kp_nm_per_rad`; None: the policy's own, else the paper's gains."""


@dataclass
class Trace:
    """What one episode recorded, one row per control step: the reference contacts and command
    in force during the step, then the state after it (m, m/s, rad; contacts +1 stance, -1
    swing; ``ground_fraction`` of the step's substeps each foot touched the ground)."""

    spec: EpisodeSpec
    dt: float
    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    yaw: np.ndarray
    speed_cmd: np.ndarray
    freq_cmd: np.ndarray
    ref: np.ndarray
    contact: np.ndarray
    ground_fraction: np.ndarray
    foot_x: np.ndarray
    foot_z: np.ndarray
    foot_clearance: np.ndarray
    fell: bool
    launch_steps: tuple[int, ...]
    obstacle_intervals: tuple[tuple[float, float], ...]
    course_end_x_m: float
    limits: dict[str, bool | float] = field(default_factory=dict)

    @property
    def steps(self) -> int:
        return len(self.x)

    @property
    def settle_steps(self) -> int:
        return int(round(self.spec.settle_s / self.dt))


def course_episode_steps(spec: EpisodeSpec, intervals: Sequence[tuple[float, float]],
                         course_end_x_m: float, dt: float) -> int:
    """Control steps for settle_s + time_slack x the time to cross the course (and margin) at
    the commanded speed; the paper's 1000 steps where there is no course."""
    if not intervals:
        return FLAT_EPISODE_STEPS
    xs = np.linspace(0.0, course_end_x_m + spec.success_margin_m, 2001)
    if spec.schedule:
        schedule = obstacle_slowdown_schedule(intervals)
        speeds = np.array([schedule(0.0, (x, 0.0)).speed_mps for x in xs])
    else:
        speeds = np.full(xs.shape, spec.speed_mps)
    travel_s = float(np.sum(np.diff(xs) / np.maximum(speeds[:-1], 1e-3)))
    return math.ceil((spec.settle_s + spec.time_slack * travel_s) / dt)


def _task_kwargs(spec: EpisodeSpec) -> dict[str, Any]:
    """The task keywords of the spec's options that are set (the task's defaults otherwise)."""
    given = {"steering_time_constant_s": spec.steering_time_constant_s, "height": spec.height_m,
             "terrain_config": spec.terrain_config, "kp_nm_per_rad": spec.kp_nm_per_rad}
    chosen = {"rear_heightmap": spec.rear_heightmap, "randomization": dict(spec.randomization),
              "actions": dict(spec.actions or ())}
    return {"noise_scale": spec.noise_scale, "perception": spec.perception,
            **{key: value for key, value in given.items() if value is not None},
            **{key: value for key, value in chosen.items() if value},
            **({"actuator": {}} if spec.actuator else {})}


def for_policy(spec: EpisodeSpec, policy: PolicyFn) -> EpisodeSpec:
    """`spec` with the rear heightmap `policy` takes and, where the spec leaves them open, its
    steering time constant, action config and motor stiffness."""
    changes: dict[str, Any] = {}
    wanted = getattr(policy, "rear_heightmap", False)
    if wanted is not False and spec.rear_heightmap != wanted:
        changes["rear_heightmap"] = wanted
    if spec.steering_time_constant_s is None:
        changes["steering_time_constant_s"] = chosen_steering_s(
            None, getattr(policy, "steering_time_constant_s", None))
    if spec.actions is None:
        changes["actions"] = tuple(sorted(getattr(policy, "actions", {}).items()))
    if spec.kp_nm_per_rad is None and getattr(policy, "kp_nm_per_rad", None) is not None:
        changes["kp_nm_per_rad"] = policy.kp_nm_per_rad
    return dataclasses.replace(spec, **changes) if changes else spec


def chosen_steering_s(forced: float | None, own: float | None) -> float:
    """The steering time constant (s): ``forced``, else the policy's ``own``, else the
    default."""
    chosen = forced if forced is not None else own
    return float(STEERING_TIME_CONSTANT_S if chosen is None else chosen)


def build_env(spec: EpisodeSpec) -> tuple[LocoEnvironment, int, tuple[float, ...]]:
    """The spec's environment, its episode length (steps) and the cube trigger positions (m);
    a first environment of the same terrain gives the obstacle intervals (about 0.1 s)."""
    course = loco_suite.load("a1", spec.task, seed=spec.seed, **_task_kwargs(spec)).task.arena
    intervals = tuple(course.obstacle_intervals_x())
    steps = spec.episode_steps or course_episode_steps(spec, intervals, course.course_end_x_m,
                                                       CONTROL_DT_S)
    kwargs = _task_kwargs(spec)
    kwargs["timing"] = TimingConfig(episode_steps=steps)
    if spec.schedule:
        kwargs["command"] = ScheduledCommand(obstacle_slowdown_schedule(intervals))
    else:
        kwargs["command"] = Command(spec.frequency_hz, spec.speed_mps)
    triggers: tuple[float, ...] = ()
    if spec.throw_before_m is not None:
        rng = np.random.default_rng([spec.seed, 0x7470])
        triggers = obstacle_triggers_x(list(intervals), -math.inf, spec.throw_before_m, rng)
        kwargs["thrown_objects"] = ThrownObjectConfig(trigger_x_m=triggers)
    env = loco_suite.load("a1", spec.task, seed=spec.seed, **kwargs)
    return env, steps, triggers


class EpisodeRecorder:
    """Records one episode into a :class:`Trace`, for any way of stepping it: per control step
    :meth:`before_step`, the step, then :meth:`after_step`."""

    _KEYS = ("x", "y", "vx", "yaw", "speed_cmd", "freq_cmd", "ref", "contact",
             "ground_fraction", "foot_x", "foot_z", "foot_clearance", "q", "qdot", "tau")

    def __init__(self, spec: EpisodeSpec, env: LocoEnvironment,
                 triggers: tuple[float, ...]) -> None:
        self.spec, self.env = spec, env
        self.rows: dict[str, list[np.ndarray]] = {key: [] for key in self._KEYS}
        self.pending = list(triggers)  # cube triggers not yet passed (base x, m)
        self.launch_steps: list[int] = []
        self.fell = False
        self._step = 0
        self._before: tuple[np.ndarray, float, float] | None = None
        arena = env.task.arena
        self._end_x = arena.course_end_x_m + spec.success_margin_m
        self._has_course = bool(arena.obstacle_intervals_x())

    def before_step(self, ref: np.ndarray, speed_mps: float, frequency_hz: float) -> None:
        """Before control step k: the reference row and the command in force during it."""
        base_x = self.env.task.walker.base_position(self.env.physics)[0]
        if any(base_x >= trigger for trigger in self.pending):  # as the task's ThrowSchedule
            self.launch_steps.append(self._step)
            self.pending = [trigger for trigger in self.pending if base_x < trigger]
        self._before = (np.array(ref, dtype=np.float64), speed_mps, frequency_hz)

    def after_step(self, contact: np.ndarray, ground_fraction: np.ndarray) -> None:
        """After the step: the base, feet and joints, the contacts and ground fractions."""
        task, physics = self.env.task, self.env.physics
        walker = task.walker
        ref, speed_mps, frequency_hz = self._before
        base = walker.base_position(physics)
        foot_pos = walker.foot_bottoms(physics)
        ground = task.arena.terrain_height(foot_pos[:, 0], foot_pos[:, 1])
        for key, value in (
            ("x", base[0]), ("y", base[1]),
            ("vx", walker.base_linear_velocity_yaw_frame(physics)[0]),
            ("yaw", walker.base_roll_pitch_yaw(physics)[2]),
            ("speed_cmd", speed_mps), ("freq_cmd", frequency_hz),
            ("ref", ref), ("contact", contact),
            ("ground_fraction", ground_fraction), ("foot_x", foot_pos[:, 0]),
            ("foot_z", foot_pos[:, 2]), ("foot_clearance", foot_pos[:, 2] - ground),
            ("q", walker.joint_angles(physics)), ("qdot", walker.joint_velocities(physics)),
            ("tau", walker.joint_torques(physics)),
        ):
            self.rows[key].append(np.array(value, dtype=np.float64))
        self._step += 1

    def course_done(self) -> bool:
        """Whether ``stop_at_course_end`` ends the episode now (base past the course end)."""
        return (self.spec.stop_at_course_end and self._has_course
                and self.rows["x"][-1] >= self._end_x)

    def trace(self) -> Trace:
        """The episode so far as a Trace (joint limits checked over all recorded steps)."""
        env = self.env
        arena = env.task.arena
        joints = env.physics.bind(env.task.walker.joints)
        arrays = {k: np.asarray(v, dtype=np.float64) for k, v in self.rows.items()}
        q_range = (joints.range[:, 0].copy(), joints.range[:, 1].copy())
        limits = within_limits(arrays.pop("q").reshape(-1, 12),
                               arrays.pop("qdot").reshape(-1, 12),
                               arrays.pop("tau").reshape(-1, 12), q_range,
                               JOINT_SPEED_LIMIT_RADPS, TORQUE_LIMIT_NM)
        for key in ("ref", "contact", "ground_fraction", "foot_x", "foot_z", "foot_clearance"):
            arrays[key] = arrays[key].reshape(-1, 4)
        return Trace(spec=self.spec, dt=env.control_timestep(), fell=self.fell,
                     launch_steps=tuple(self.launch_steps),
                     obstacle_intervals=tuple(arena.obstacle_intervals_x()),
                     course_end_x_m=float(arena.course_end_x_m), limits=limits, **arrays)

