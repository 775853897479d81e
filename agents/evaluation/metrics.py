"""Episode-level metrics of the evaluation suite (the paper defines only the Hamming formula).

* Window: the control steps from ``settle_s`` (2 s) to the episode's end; episodes that fell
  before it are left out. All tracking metrics pool the windows of all episodes.
* Velocity error: RMSE of the base's yaw-frame forward velocity (noise-free, end of each step)
  against the commanded speed in force during the step, with mean, std and bias.
* Hamming similarity: 1 - mean(|ref - act| / 2), ref the reference contacts and act the touch
  contacts (+1 stance, -1 swing); fractional variant (paper's code): act = 2 g - 1, g the
  fraction of substeps the foot touched the ground.
* Trunk yaw (rad, 0 along +x): its mean is the heading bias of a crab-walking policy.
* Success: no fall and |y| <= ``max_lateral_m`` throughout, and on a course the base ``margin``
  m past its end in time; a failure is the first of ``FAILURE_MODES`` it hit. Rates come with
  a 95 % Wilson interval (20 seeds at 95 %: 76-99 %; contact-rich episodes are chaotic).
* Lateral recovery after a cube launched at step k: the peak |y - y[k-1]| within ``window_s``;
  recovered if |y| then comes back within ``tol_m`` of |y[k-1]|.
* Rear lag: per obstacle, the second rear foot's passing its far end minus the second front's.
* Foot clearance: the front soles' highest clearance within ``approach_m`` before the riser.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy import stats

from agents.evaluation.rollout import Trace
from agents.evaluation.trajectory_metrics import (
    duty_factor,
    fractional_contact,
    gait_frequency_hz,
    hamming_similarity,
    velocity_stats,
)

CHATTER_STEPS = 3
"""Stance or swing runs shorter than this (75 ms; a phase lasts >= 167 ms at 3 Hz) are contact
chatter, not steps, when measuring gait frequency."""

NAN = float("nan")


def _windows(traces: Sequence[Trace]) -> list[tuple[Trace, slice]]:
    """Each trace with its post-settling window, leaving out traces with an empty one."""
    return [(t, slice(t.settle_steps, t.steps)) for t in traces if t.steps > t.settle_steps]


def rounded(values: Any, decimals: int = 4) -> list:
    """A JSON-ready list of rounded floats from an array-like (metrics, figure series)."""
    return np.round(np.asarray(values, dtype=np.float64), decimals).tolist()


def gait_summary(traces: Sequence[Trace]) -> dict[str, object]:
    """Hamming similarities (binary, fractional), gait frequency and duty factor per foot
    (means over episodes); NaN when no episode lasted past the settling time."""
    windows = _windows(traces)
    if not windows:
        nan4 = [NAN] * 4
        return {"hamming": NAN, "hamming_per_foot": nan4, "hamming_fractional": NAN,
                "hamming_fractional_per_foot": nan4, "gait_frequency_hz_per_foot": nan4,
                "duty_factor_per_foot": nan4}
    ref = np.concatenate([t.ref[w] for t, w in windows])
    act = np.concatenate([t.contact[w] for t, w in windows])
    frac = fractional_contact(np.concatenate([t.ground_fraction[w] for t, w in windows]))
    freq = np.mean([gait_frequency_hz(t.contact[w], t.dt, CHATTER_STEPS)
                    for t, w in windows], axis=0)
    duty = np.mean([duty_factor(t.contact[w]) for t, w in windows], axis=0)
    return {
        "hamming": round(float(hamming_similarity(ref, act, axis=None)), 6),
        "hamming_per_foot": rounded(hamming_similarity(ref, act), 6),
        "hamming_fractional": round(float(hamming_similarity(ref, frac, axis=None)), 6),
        "hamming_fractional_per_foot": rounded(hamming_similarity(ref, frac), 6),
        "gait_frequency_hz_per_foot": rounded(freq, 6),
        "duty_factor_per_foot": rounded(duty, 6),
    }


PERCENTILES = (5, 25, 50, 75, 95)


def velocity_summary(traces: Sequence[Trace]) -> dict[str, object]:
    """Velocity error (RMSE, mean, std, bias, m/s) pooled over the windows, the percentiles
    ``PERCENTILES`` (box plots) and each episode's mean velocity."""
    windows = _windows(traces)
    if not windows:
        return {"rmse_mps": NAN, "mean_mps": NAN, "std_mps": NAN, "bias_mps": NAN,
                "percentiles_mps": [NAN] * len(PERCENTILES), "episode_mean_mps": []}
    v = np.concatenate([t.vx[w] for t, w in windows])
    v_cmd = np.concatenate([t.speed_cmd[w] for t, w in windows])
    stats = velocity_stats(v, v_cmd)
    return {
        "rmse_mps": round(stats.rmse_mps, 6), "mean_mps": round(stats.mean_mps, 6),
        "std_mps": round(stats.std_mps, 6), "bias_mps": round(stats.bias_mps, 6),
        "percentiles_mps": rounded(np.percentile(v, PERCENTILES), 6),
        "episode_mean_mps": rounded([float(np.mean(t.vx[w])) for t, w in windows], 6),
    }


def heading_summary(traces: Sequence[Trace]) -> dict[str, float]:
    """Mean and RMS trunk yaw (rad) pooled over the windows, see module doc; NaN if none."""
    windows = _windows(traces)
    if not windows:
        return {"yaw_mean_rad": NAN, "yaw_rms_rad": NAN}
    yaw = np.concatenate([t.yaw[w] for t, w in windows])
    return {"yaw_mean_rad": round(float(np.mean(yaw)), 6),
            "yaw_rms_rad": round(float(np.sqrt(np.mean(yaw**2))), 6)}


FAILURE_MODES = ("fell", "left_course", "too_slow")
"""Why an episode failed, checked in this order: a fall, |y| beyond the course's half width,
or the time limit reached short of the course end."""


def failure_mode(trace: Trace, margin_m: float | None = None,
                 max_lateral_m: float = 1.5) -> str | None:
    """None when the episode succeeded (module doc), else the first of FAILURE_MODES it hit;
    ``margin_m`` defaults to the spec's ``success_margin_m``."""
    if trace.fell or trace.steps == 0:
        return "fell"
    if float(np.max(np.abs(trace.y))) > max_lateral_m:
        return "left_course"
    if not trace.obstacle_intervals:
        return None
    margin = trace.spec.success_margin_m if margin_m is None else margin_m
    return None if float(np.max(trace.x)) >= trace.course_end_x_m + margin else "too_slow"


def obstacles_crossed(trace: Trace) -> float:
    """Fraction of the course's obstacles whose far end the base passed (NaN without any)."""
    if not trace.obstacle_intervals:
        return NAN
    furthest = float(np.max(trace.x, initial=-np.inf))
    ends = np.array([end for _, end in trace.obstacle_intervals])
    return float(np.mean(furthest > ends))


FRONT_FEET, REAR_FEET = (0, 1), (2, 3)
"""Indices of the front (FR, FL) and rear (RR, RL) feet in a Trace's foot columns."""


def rear_lag_s(trace: Trace) -> float:
    """Mean time (s) from the second front foot's passing an obstacle's far end to the second
    rear foot's (NaN if none); beyond ~0.6 s the unseen rear feet (paper, Sec. VI) stalled."""
    lags = []
    for _, end in trace.obstacle_intervals:
        passed = trace.foot_x > end  # (steps, 4)
        if not passed.any(axis=0).all():
            continue
        first = np.argmax(passed, axis=0)  # first step each foot is past the end
        lags.append((first[list(REAR_FEET)].max() - first[list(FRONT_FEET)].max()) * trace.dt)
    return float(np.mean(lags)) if lags else NAN


def front_foot_trapped(trace: Trace) -> bool:
    """Whether the episode ended with a front foot behind the near edge of an obstacle the
    base had passed: caught where only `rear_heightmap="body"` sees."""
    if trace.steps == 0:
        return False
    base_x, front_x = trace.x[-1], trace.foot_x[-1, list(FRONT_FEET)]
    return any(base_x > start and bool(np.any(front_x < start))
               for start, _ in trace.obstacle_intervals)


def success(trace: Trace, margin_m: float | None = None, max_lateral_m: float = 1.5) -> bool:
    """Crossed the whole course without falling or leaving it sideways (module doc)."""
    return failure_mode(trace, margin_m, max_lateral_m) is None


SUCCESS_CONFIDENCE = 0.95
"""Confidence level of the success rates' intervals."""


def success_interval(successes: int, episodes: int,
                     confidence: float = SUCCESS_CONFIDENCE) -> tuple[float, float]:
    """Wilson score interval (lower, upper) of `successes` in `episodes` (NaN without any)."""
    if episodes == 0:
        return NAN, NAN
    interval = stats.binomtest(successes, episodes).proportion_ci(confidence, method="wilson")
    return round(float(interval.low), 6), round(float(interval.high), 6)


def outcome_summary(traces: Sequence[Trace], max_lateral_m: float = 1.5) -> dict[str, object]:
    """Success rate (with its 95 % interval), fall rate and mean furthest base x (m)."""
    n = max(len(traces), 1)
    successes = sum(success(t, max_lateral_m=max_lateral_m) for t in traces)
    return {
        "episodes": len(traces),
        "success_rate": round(successes / n, 6),
        "success_interval": list(success_interval(successes, len(traces))),
        "fall_rate": round(sum(t.fell for t in traces) / n, 6),
        "progress_x_m": round(float(np.mean([np.max(t.x, initial=0.0) for t in traces]))
                              if traces else NAN, 6),
    }


def lateral_recovery(y: np.ndarray, launch_steps: Sequence[int], dt: float,
                     window_s: float = 4.0, tol_m: float = 0.1) -> list[dict[str, object]]:
    """Per launch: peak deviation |y - y_pre| (m), whether |y| came back within tol of
    |y_pre|, and when (s after the launch; NaN if not)."""
    out = []
    n = int(round(window_s / dt))
    for k in launch_steps:
        y_pre = float(y[k - 1]) if k > 0 else 0.0
        seg = np.asarray(y[k:k + n], dtype=np.float64)
        if seg.size == 0:
            continue
        peak = int(np.argmax(np.abs(seg - y_pre)))
        back = np.nonzero(np.abs(seg[peak:]) <= abs(y_pre) + tol_m)[0]
        out.append({
            "peak_deviation_m": round(float(np.abs(seg[peak] - y_pre)), 6),
            "recovered": bool(back.size),
            "recovery_time_s": round(float((peak + back[0] + 1) * dt), 6) if back.size else NAN,
        })
    return out


def approach_clearance(trace: Trace, approach_m: float = 0.3) -> float:
    """Highest front-foot sole clearance (m) within ``approach_m`` before the first riser,
    mean over the front feet that got there (NaN if none did)."""
    if not trace.obstacle_intervals:
        return NAN
    riser = trace.obstacle_intervals[0][0]
    apexes = []
    for foot in FRONT_FEET:
        near = (trace.foot_x[:, foot] >= riser - approach_m) & (trace.foot_x[:, foot] < riser)
        if np.any(near):
            apexes.append(float(np.max(trace.foot_clearance[near, foot])))
    return float(np.mean(apexes)) if apexes else NAN


def nanmean(values: Sequence[float]) -> float:
    """Mean of the finite values (NaN if none), rounded for reports."""
    finite = [v for v in values if np.isfinite(v)]
    return round(float(np.mean(finite)), 6) if finite else NAN


def limits_summary(limits: Sequence[Mapping[str, bool | float]]) -> dict[str, object]:
    """Whether joint angles, speeds and torques stayed within the hardware limits in every
    episode (``Trace.limits``), with the largest violations."""
    keys = ("q_violation_rad", "qdot_violation_radps", "tau_violation_nm")
    worst = {k: max((float(item[k]) for item in limits), default=0.0) for k in keys}
    return {
        "episodes": len(limits),
        "all_ok": all(bool(item["all_ok"]) for item in limits),
        "episodes_ok": sum(bool(item["all_ok"]) for item in limits),
        **{k: round(v, 6) for k, v in worst.items()},
    }
