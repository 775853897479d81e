"""Task-level commands (gait frequency, speed, gait) and the per-step target displacement.

Paper Sec. "Training Curriculum": U(1.5, 2.5) Hz and U(0.4, 0.8) m/s per episode.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks import _commands

VALID_GAITS: tuple[str, ...] = ("trot", "walk", "pace", "bound", "pronk")
MAX_FREQUENCY_HZ = 5.0  # above it a cycle spans < 8 control steps at 40 Hz
MAX_SPEED_MPS = 1.5  # about the A1's maximum trotting speed
LATERAL_FRACTION = 0.5  # lateral target bound, fraction of the forward step (authors' code)
# Steering time constant (s) back to y = lateral_target; the authors' code's one control step
# is bang-bang steering that swings the yaw +-25 deg.
STEERING_TIME_CONSTANT_S = 0.5


@dataclass(frozen=True)
class Command:
    """One task-level command: CPG frequency 1/T, speed along world +x, lateral line y, gait."""

    frequency_hz: float = 2.0
    speed_mps: float = 0.6
    lateral_target_m: float = 0.0
    gait: str = "trot"
    duty_factor: float = 0.5

    def __post_init__(self) -> None:
        f = self.frequency_hz
        if not (math.isfinite(f) and 0.0 < f <= MAX_FREQUENCY_HZ):
            raise ValueError(f"frequency_hz must be finite in (0, {MAX_FREQUENCY_HZ}], got {f}")
        v = self.speed_mps
        if not (math.isfinite(v) and 0.0 <= v <= MAX_SPEED_MPS):
            raise ValueError(f"speed_mps must be finite in [0, {MAX_SPEED_MPS}], got {v}")
        if not math.isfinite(self.lateral_target_m):
            raise ValueError(f"lateral_target_m must be finite, got {self.lateral_target_m}")
        if self.gait not in VALID_GAITS:
            raise ValueError(f"gait must be one of {VALID_GAITS}, got {self.gait!r}")
        d = self.duty_factor
        if not (math.isfinite(d) and 0.0 < d < 1.0):
            raise ValueError(f"duty_factor must be finite in (0, 1), got {d}")


class CommandSource(Protocol):
    """Common interface: ``reset(rng)`` once per episode, then ``source(time_s, base_xy)``.
    ``held = True``: the command is fixed per episode, so a batch asks it once per episode."""

    held: bool

    def reset(self, rng: np.random.Generator) -> None: ...

    def __call__(self, time_s: float, base_xy: ArrayLike) -> Command: ...


class ConstantCommand:
    """The same command at every step and in every episode."""

    held = True

    def __init__(self, command: Command = Command()):
        self.command = command

    def reset(self, rng: np.random.Generator) -> None:
        """Nothing to sample."""

    def __call__(self, time_s: float, base_xy: ArrayLike) -> Command:
        return self.command


def command_vector(command: Command) -> tuple[float, float, float, float, int]:
    """The observation's `command` entry: (frequency_hz, speed_mps, lateral_target_m,
    duty_factor, gait index in `VALID_GAITS`)."""
    return (command.frequency_hz, command.speed_mps, command.lateral_target_m,
            command.duty_factor, VALID_GAITS.index(command.gait))


def _check_range(name: str, value_range: tuple[float, float]) -> None:
    low, high = value_range
    if not low <= high:
        raise ValueError(f"{name} must be (low, high) with low <= high, got {value_range}")


class SampledCommand:
    """Command sampled uniformly per episode at :meth:`reset`, then held (paper's training)."""

    held = True

    def __init__(self, frequency_range_hz: tuple[float, float] = (1.5, 2.5),
                 speed_range_mps: tuple[float, float] = (0.4, 0.8),
                 duty_factor_range: tuple[float, float] = (0.5, 0.5),
                 lateral_target_m: float = 0.0, gait: str = "trot"):
        ranges = {"frequency_range_hz": frequency_range_hz, "speed_range_mps": speed_range_mps,
                  "duty_factor_range": duty_factor_range}
        for name, value_range in ranges.items():
            _check_range(name, value_range)
        for i in range(2):  # both range ends must be valid commands
            Command(frequency_hz=frequency_range_hz[i], speed_mps=speed_range_mps[i],
                    lateral_target_m=lateral_target_m, gait=gait,
                    duty_factor=duty_factor_range[i])
        self.frequency_range_hz = frequency_range_hz
        self.speed_range_mps = speed_range_mps
        self.duty_factor_range = duty_factor_range
        self.lateral_target_m = lateral_target_m
        self.gait = gait
        self.command: Command | None = None

    def reset(self, rng: np.random.Generator) -> None:
        """Draw this episode's frequency, speed and duty factor."""
        self.command = Command(
            frequency_hz=float(rng.uniform(*self.frequency_range_hz)),
            speed_mps=float(rng.uniform(*self.speed_range_mps)),
            lateral_target_m=self.lateral_target_m, gait=self.gait,
            duty_factor=float(rng.uniform(*self.duty_factor_range)))

    def __call__(self, time_s: float, base_xy: ArrayLike) -> Command:
        if self.command is None:
            raise RuntimeError("SampledCommand.reset(rng) must be called first")
        return self.command


class ScheduledCommand:
    """Deterministic command from ``fn(time_s, base_xy)`` (e.g. an obstacle schedule)."""

    held = False

    def __init__(self, fn: Callable[[float, ArrayLike], Command]):
        self.fn = fn

    def reset(self, rng: np.random.Generator) -> None:
        """Nothing to sample: the schedule is deterministic."""

    def __call__(self, time_s: float, base_xy: ArrayLike) -> Command:
        return self.fn(time_s, base_xy)


def _blend(fast: Command, slow: Command, s: float) -> Command:
    """Linear interpolation from ``fast`` (s = 0) to ``slow`` (s = 1); gait switches at 0.5."""

    def lerp(name: str) -> float:
        return getattr(fast, name) + s * (getattr(slow, name) - getattr(fast, name))

    return Command(frequency_hz=lerp("frequency_hz"), speed_mps=lerp("speed_mps"),
                   lateral_target_m=lerp("lateral_target_m"),
                   gait=slow.gait if s >= 0.5 else fast.gait, duty_factor=lerp("duty_factor"))


def obstacle_slowdown_schedule(
    obstacle_x_intervals: Sequence[tuple[float, float]],
    fast: Command = Command(3.0, 0.8),
    slow: Command = Command(2.0, 0.4),
    ramp_m: float = 0.5,
) -> Callable[[float, ArrayLike], Command]:
    """Paper's gait-transition schedule of base x (m), for ScheduledCommand: ``fast`` on flat
    ground, ramped linearly over ``ramp_m`` to ``slow`` over each obstacle interval."""
    intervals = np.asarray(obstacle_x_intervals, dtype=np.float64).reshape(-1, 2)
    if not np.all(np.isfinite(intervals)) or np.any(intervals[:, 0] > intervals[:, 1]):
        raise ValueError(f"intervals must be finite (x_start <= x_end), got {intervals.tolist()}")
    if not ramp_m >= 0.0:
        raise ValueError(f"ramp_m must be >= 0, got {ramp_m}")

    def schedule(time_s: float, base_xy: ArrayLike) -> Command:
        x = float(np.asarray(base_xy, dtype=np.float64)[0])
        gap_m = np.maximum(np.maximum(intervals[:, 0] - x, x - intervals[:, 1]), 0.0)
        if ramp_m > 0.0:
            blend = np.clip(1.0 - gap_m / ramp_m, 0.0, 1.0)
        else:
            blend = (gap_m == 0.0).astype(np.float64)
        return _blend(fast, slow, float(np.max(blend, initial=0.0)))

    return schedule


def steering_displacement(base_xy: ArrayLike, speed_mps: ArrayLike, lateral_target_m: ArrayLike,
                          control_dt_s: float,
                          time_constant_s: float = STEERING_TIME_CONSTANT_S
                          ) -> NDArray[np.float64]:
    """Target base displacement over one control step (m), world frame, (..., 2), for speeds
    and lateral lines broadcasting against ``base_xy[..., 0]`` (one per env of a batch).

    dx = speed dt; dy = clip((y_target - y) dt / tau, +-LATERAL_FRACTION dx) (authors' code
    with tau = dt).
    """
    if not (math.isfinite(time_constant_s) and time_constant_s > 0.0):
        raise ValueError(f"time_constant_s must be finite and > 0, got {time_constant_s}")
    xy = np.asarray(base_xy, dtype=np.float64)
    speed = np.asarray(speed_mps, dtype=np.float64)
    lateral = np.asarray(lateral_target_m, dtype=np.float64)
    batch = xy.shape[:-1]
    if speed.shape != batch or lateral.shape != batch:
        batch = np.broadcast_shapes(batch, speed.shape, lateral.shape)
        xy, speed, lateral = (np.broadcast_to(xy, batch + (2,)), np.broadcast_to(speed, batch),
                              np.broadcast_to(lateral, batch))
    out = np.empty(batch + (2,))
    _commands.steering(np.ascontiguousarray(xy), np.ascontiguousarray(speed),
                       np.ascontiguousarray(lateral), control_dt_s,
                       control_dt_s / time_constant_s, LATERAL_FRACTION, out)
    return out


def to_yaw_frame(vector_xy: ArrayLike, yaw_rad: ArrayLike) -> NDArray[np.float64]:
    """World-frame (..., 2) vectors expressed in the frame rotated by yaw_rad about z."""
    world = np.asarray(vector_xy, dtype=np.float64)
    yaw = np.asarray(yaw_rad, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    dx, dy = world[..., 0], world[..., 1]
    out = np.empty(world.shape)
    out[..., 0] = c * dx + s * dy
    out[..., 1] = c * dy - s * dx
    return out
