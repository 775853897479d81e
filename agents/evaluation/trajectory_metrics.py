"""Metrics of trajectory arrays (numpy only): contact similarity, velocity error, gait
statistics, hardware limits. Contacts are +1 stance, -1 swing; time is axis 0 of every array.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks.rewards import Value, as_value


def hamming_similarity(ref: ArrayLike, act: ArrayLike, axis: int | None = 0) -> Value:
    """Contact similarity 1 - mean(|ref - act| / 2) (paper Sec. "Controllable Trotting Gait"),
    per foot over time (``axis=0``) or overall (``axis=None``); ``act`` binary or fractional."""
    r = np.asarray(ref, dtype=np.float64)
    a = np.asarray(act, dtype=np.float64)
    if r.shape != a.shape:
        raise ValueError(f"ref and act shapes differ: {r.shape} vs {a.shape}")
    return as_value(1.0 - np.mean(np.abs(r - a) / 2.0, axis=axis))


def fractional_contact(ground_fraction: ArrayLike) -> Value:
    """Measured contact 2 g - 1 in [-1, 1] from the fraction g of a step a foot was on the
    ground: the authors' (dt - 2 air_time) / dt."""
    return as_value(2.0 * np.asarray(ground_fraction, dtype=np.float64) - 1.0)


@dataclass(frozen=True)
class VelocityStats:
    """Velocity-tracking statistics (m/s) of :func:`velocity_stats`."""

    rmse_mps: float
    mean_mps: float
    std_mps: float
    bias_mps: float


def velocity_rmse(v: ArrayLike, v_target: ArrayLike) -> float:
    """RMSE (m/s) of the base's yaw-frame forward velocity ``v`` (one sample per control step)
    against ``v_target``, a scalar or per sample; our definition (the paper publishes none)."""
    err = np.asarray(v, dtype=np.float64) - np.asarray(v_target, dtype=np.float64)
    if err.size == 0:
        raise ValueError("velocity_rmse needs at least one sample")
    return float(np.sqrt(np.mean(np.square(err))))


def velocity_stats(v: ArrayLike, v_target: ArrayLike) -> VelocityStats:
    """RMSE plus mean and (population) std of ``v`` and the mean error v - v_target (m/s)."""
    vel = np.asarray(v, dtype=np.float64)
    rmse = velocity_rmse(vel, v_target)
    bias = float(np.mean(vel - np.asarray(v_target, dtype=np.float64)))
    return VelocityStats(
        rmse_mps=rmse, mean_mps=float(np.mean(vel)), std_mps=float(np.std(vel)), bias_mps=bias
    )


def _stance(contacts: ArrayLike) -> NDArray[np.bool_]:
    c = np.asarray(contacts, dtype=np.float64)
    if c.ndim == 0 or c.shape[0] == 0:
        raise ValueError("contacts must have a non-empty time axis 0")
    return c > 0.0


def debounce(stance: np.ndarray, min_run_steps: int) -> np.ndarray:
    """Boolean contacts (T, ...) with runs shorter than `min_run_steps` (contact chatter)
    merged into the run before them."""
    if min_run_steps <= 1:
        return stance
    out = np.array(stance, dtype=bool).reshape(stance.shape[0], -1)
    for column in out.T:
        start = 0
        for k in range(1, len(column) + 1):
            if k == len(column) or column[k] != column[start]:
                if k - start < min_run_steps and start > 0:
                    column[start:k] = column[start - 1]
                start = k
    return out.reshape(stance.shape)


def gait_frequency_hz(contacts: ArrayLike, dt: float, min_run_steps: int = 1) -> Value:
    """Stance onsets per second per foot (Hz): (onsets - 1) / (first to last onset), the inverse
    mean stride period whatever the window cuts, else onsets / (T dt); `min_run_steps` as
    `debounce`."""
    if dt <= 0.0:
        raise ValueError(f"dt must be > 0, got {dt}")
    stance = debounce(_stance(contacts), min_run_steps)
    onset = stance[1:] & ~stance[:-1]  # (T-1, ...); onset[k] is at step k + 1
    count = np.sum(onset, axis=0)
    steps = np.arange(1, stance.shape[0]).reshape((-1,) + (1,) * (stance.ndim - 1))
    first = np.min(np.where(onset, steps, stance.shape[0]), axis=0, initial=stance.shape[0])
    last = np.max(np.where(onset, steps, 0), axis=0, initial=0)
    span_s = (last - first) * dt
    periodic = count >= 2
    freq = np.where(
        periodic,
        (count - 1) / np.where(periodic, span_s, 1.0),
        count / (stance.shape[0] * dt),
    )
    return as_value(freq)


def duty_factor(contacts: ArrayLike) -> Value:
    """Fraction of samples in stance (value > 0) per foot, over time axis 0."""
    return as_value(np.mean(_stance(contacts), axis=0))


def within_limits(
    q: ArrayLike,
    qdot: ArrayLike,
    tau: ArrayLike,
    q_range: tuple[ArrayLike, ArrayLike],
    qdot_max: ArrayLike,
    tau_max: ArrayLike,
) -> dict[str, bool | float]:
    """Joint angles (rad), velocities (rad/s) and torques (N m) against hardware limits: the
    ``*_ok`` flags and the largest violations (0 when within)."""
    q_arr = np.asarray(q, dtype=np.float64)
    q_min = np.asarray(q_range[0], dtype=np.float64)
    q_max = np.asarray(q_range[1], dtype=np.float64)
    violations = {
        "q": np.maximum(q_min - q_arr, q_arr - q_max),
        "qdot": np.abs(np.asarray(qdot, dtype=np.float64)) - np.asarray(qdot_max, np.float64),
        "tau": np.abs(np.asarray(tau, dtype=np.float64)) - np.asarray(tau_max, np.float64),
    }
    worst = {name: max(float(np.max(v, initial=0.0)), 0.0) for name, v in violations.items()}
    result: dict[str, bool | float] = {f"{name}_ok": worst[name] == 0.0 for name in worst}
    result["all_ok"] = all(worst[name] == 0.0 for name in worst)
    result["q_violation_rad"] = worst["q"]
    result["qdot_violation_radps"] = worst["qdot"]
    result["tau_violation_nm"] = worst["tau"]
    return result
