"""Episode-level metrics of the evaluation suite, on the pure maths of
:mod:`agents.evaluation.trajectory_metrics`.

Definitions (the paper publishes none beyond the Hamming formula):

* Window: every metric of tracking uses the control steps from ``settle_s`` (2 s by default;
  the robot starts from a stand and the CPG from a random phase) to the episode's end
  (time limit, fall, or the course end); an episode that fell before it is left out.
* Velocity error: RMSE of the base forward velocity, i.e. the yaw-aligned x component of the
  trunk's linear velocity at the end of each control step (noise-free, 40 Hz), against the
  commanded speed in force during that step, pooled over the windows of all episodes. The
  mean and (population) std of the samples and the bias mean(v - v_cmd) come with it.
* Hamming similarity: 1 - mean(|ref - act| / 2) with ref the reference contacts (row 0) in
  force during a step and act the binary touch-sensor contacts at its end (+1 stance,
  -1 swing), pooled over the windows, per foot (FR, FL, RR, RL) and over all feet. The
  fractional variant (paper's code) uses act = 2 g - 1, g the fraction of the step's 25
  substeps the foot touched the ground.
* Trunk yaw: the trunk's yaw (rad, 0 facing the course direction +x) over the windows; its
  mean is the heading bias of a policy that walks its path with the trunk turned (crab-walks),
  which the velocity metric, taken along the trunk's heading, reads as a slower gait.
* Success: the episode did not fall (trunk tilt beyond 60 degrees), the base got
  ``margin`` m past the course end (the end of the last obstacle) within the episode, and it
  never left the course sideways (|y| <= ``max_lateral_m``). On flat ground: no fall.
  A failed episode is put down to the first of these it missed (``FAILURE_MODES``): a fall,
  leaving the course, or too slow (still short of the end when its time was up).
  A success rate comes with its Wilson score interval (95 %): over 20 seeds a rate of 95 %
  spans 76-99 %, and episodes with contacts are chaotic (another MuJoCo release moved a
  20-seed rate by 20 points, `loco_suite.provenance`), so rates closer than that are not
  told apart.
* Lateral recovery after a thrown cube (launched at step k): the peak |y - y[k-1]| over the
  next ``window_s``; recovered if afterwards |y| comes back within ``tol_m`` of |y[k-1]|
  (the reference path is the line y = 0, which the target steers back to).
* Rear lag: per obstacle all four feet passed, the time from the second front foot's passing
  its far end to the second rear foot's, averaged over the course's obstacles.
* Foot clearance: the highest the front feet's soles get above the terrain below them while
  they are within ``approach_m`` before the first obstacle's riser.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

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
FRONT_FEET = (0, 1)


def _windows(traces: Sequence[Trace]) -> list[tuple[Trace, slice]]:
    """Each trace with its post-settling window, leaving out traces with an empty one."""
    out = []
    for trace in traces:
        window = slice(trace.settle_steps, trace.steps)
        if trace.steps > trace.settle_steps:
            out.append((trace, window))
    return out


def _floats(values: np.ndarray | float) -> list[float] | float:
    return np.asarray(values, dtype=np.float64).round(6).tolist()


def gait_summary(traces: Sequence[Trace]) -> dict[str, object]:
    """Hamming similarities (binary, fractional), gait frequency and duty factor per foot.

    Frequencies and duty factors (from the binary contacts) are means over episodes; NaN
    everywhere when no episode lasted past the settling time.
    """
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
        "hamming_per_foot": _floats(hamming_similarity(ref, act)),
        "hamming_fractional": round(float(hamming_similarity(ref, frac, axis=None)), 6),
        "hamming_fractional_per_foot": _floats(hamming_similarity(ref, frac)),
        "gait_frequency_hz_per_foot": _floats(freq),
        "duty_factor_per_foot": _floats(duty),
    }


PERCENTILES = (5, 25, 50, 75, 95)


def velocity_summary(traces: Sequence[Trace]) -> dict[str, object]:
    """Velocity error (RMSE, mean, std, bias, m/s) pooled over the windows, see module doc.

    Also the sample percentiles ``PERCENTILES`` (box plots) and each episode's mean velocity.
    """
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
        "percentiles_mps": _floats(np.percentile(v, PERCENTILES)),
        "episode_mean_mps": _floats([float(np.mean(t.vx[w])) for t, w in windows]),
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
    """None when the episode succeeded (module doc), else the first of FAILURE_MODES it hit.

    ``margin_m`` defaults to the spec's ``success_margin_m``.
    """
    if trace.fell or trace.steps == 0:
        return "fell"
    if float(np.max(np.abs(trace.y))) > max_lateral_m:
        return "left_course"
    if not trace.obstacle_intervals:
        return None
    margin = trace.spec.success_margin_m if margin_m is None else margin_m
    return None if float(np.max(trace.x)) >= trace.course_end_x_m + margin else "too_slow"


def obstacles_crossed(trace: Trace) -> float:
    """Fraction of the course's obstacles whose far end the base passed (NaN without any):
    how far a failed episode got, e.g. a "too_slow" one that ran out of time."""
    if not trace.obstacle_intervals:
        return NAN
    furthest = float(np.max(trace.x, initial=-np.inf))
    ends = np.array([end for _, end in trace.obstacle_intervals])
    return float(np.mean(furthest > ends))


FRONT_FEET, REAR_FEET = (0, 1), (2, 3)
"""Indices of the front (FR, FL) and rear (RR, RL) feet in a Trace's foot columns."""


def rear_lag_s(trace: Trace) -> float:
    """Mean over the obstacles all four feet passed (NaN if none) of the time from the
    second front foot's passing an obstacle's far end to the second rear foot's (s).

    A trot at speed v passes it in about the feet's spacing over v (0.37 m / 0.6 m/s =
    0.6 s); the excess is the time the rear feet, which the front heightmap never sees
    (paper, Sec. VI), spend stalled at the obstacle.
    """
    lags = []
    for _, end in trace.obstacle_intervals:
        passed = trace.foot_x > end  # (steps, 4)
        if not passed.any(axis=0).all():
            continue
        first = np.argmax(passed, axis=0)  # first step each foot is past the end
        lags.append((first[list(REAR_FEET)].max() - first[list(FRONT_FEET)].max()) * trace.dt)
    return float(np.mean(lags)) if lags else NAN


def front_foot_trapped(trace: Trace) -> bool:
    """Whether the episode ended with a front foot behind an obstacle's near edge that the
    base had passed: the foot caught behind a bar between the legs, where neither the front
    heightmap (from 0.205 m ahead of the base) nor the 8 x 8 rear grid (to 0.05 m behind it)
    sees (`rear_heightmap="body"` does)."""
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
    """Wilson score interval (lower, upper) of a success rate of `successes` in `episodes`
    (scipy's `binomtest`; NaN without episodes)."""
    if episodes == 0:
        return NAN, NAN
    interval = stats.binomtest(successes, episodes).proportion_ci(confidence, method="wilson")
    return round(float(interval.low), 6), round(float(interval.high), 6)


def outcome_summary(traces: Sequence[Trace], max_lateral_m: float = 1.5) -> dict[str, object]:
    """Success and fall rates (the success rate with its 95 % interval), and the furthest
    base x reached (mean over episodes, m)."""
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
    |y_pre|, and how long after the launch (s; NaN if not). See module doc."""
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
    episode (``Trace.limits`` of each, sampled at the end of each control step), with the
    largest violations."""
    keys = ("q_violation_rad", "qdot_violation_radps", "tau_violation_nm")
    worst = {k: max((float(item[k]) for item in limits), default=0.0) for k in keys}
    return {
        "episodes": len(limits),
        "all_ok": all(bool(item["all_ok"]) for item in limits),
        "episodes_ok": sum(bool(item["all_ok"]) for item in limits),
        **{k: round(v, 6) for k, v in worst.items()},
    }
