"""Policy-action post-processing into PD joint targets (paper Sec. "Setup of Simulation").

Order, as in the authors' code: (1) clip the policy output to +-clip_rad and add the offset
pose; (2) Butterworth low-pass filter; (3) rate limit to within rate_limit_rad of the measured
joint angle. The paper's text lists the rate limit before the filter; the code's order is used
because it makes the rate limit the last, hard, safety bound.

The authors' code re-applies the rate limit at every 1 ms physics substep against the
then-current angle. ``rate_limit_mode`` chooses: "control_step" (default; the shipped policies
were trained with it) applies it here once per control step against the angle measured at its
start; "physics_step" (the code) leaves the bound to the robot's actuators, which MuJoCo
evaluates in every substep (:meth:`loco_suite.walkers.a1.A1.limit_position_error`). They differ:
with the bound fixed for a whole 25 ms step the PD torque decays as the joint closes in, so over
100 ms from rest a thigh travels 0.42 rad against 0.62 rad with the per-substep bound.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

NUM_JOINTS = 12
LEG_OFFSET_POSE_RAD = (0.0, 0.67, -1.25)  # hip, thigh, calf; authors' code
NUM_LEGS = 4
JOINTS_PER_LEG = NUM_JOINTS // NUM_LEGS
KNEE_INDEX_IN_LEG = 2  # (hip, thigh, calf): the calf joint is the knee
RateLimitMode = Literal["control_step", "physics_step"]
RATE_LIMIT_MODES: tuple[str, ...] = ("control_step", "physics_step")


@dataclass(frozen=True)
class ActionConfig:
    """Action-processing parameters; defaults are the paper's and its code's.

    Attributes:
        offset_pose_rad: pose the clipped actions are added to, 12 joints, FR, FL, RR, RL.
        clip_rad: bound on |action| before the offset is added.
        filter_cutoff_hz: Butterworth low-pass cutoff.
        control_rate_hz: sampling rate of the filter (the policy rate).
        filter_order: Butterworth order (the paper: first order).
        rate_limit_rad: bound on |q_target - q_measured|.
        rate_limit_mode: where the bound is applied, "control_step" (by the pipeline, once per
            control step) or "physics_step" (authors' code: by the actuators in every substep).
        enable_filter: apply the low-pass filter.
        enable_rate_limit: apply the rate limit.
        joint_limit_margin_rad: keep every PD target this far inside its joint's range, the
            last bound applied (not in the paper; None: targets may leave the range, as the
            paper's: the shipped policies' joints then overshoot it on 7 cm stairs).
        knee_extension_margin_rad: keep the knees' (calves') PD targets this far from their
            extended stop instead, the end a loaded push-off on stairs overshoots its target
            by up to ~0.09 rad (not in the paper; None: `joint_limit_margin_rad` there too).
    """

    offset_pose_rad: tuple[float, ...] = LEG_OFFSET_POSE_RAD * NUM_LEGS
    clip_rad: float = 0.5
    filter_cutoff_hz: float = 4.0
    control_rate_hz: float = 40.0
    filter_order: int = 1
    rate_limit_rad: float = 0.15
    rate_limit_mode: RateLimitMode = "control_step"
    enable_filter: bool = True
    enable_rate_limit: bool = True
    joint_limit_margin_rad: float | None = None
    knee_extension_margin_rad: float | None = None

    def __post_init__(self) -> None:
        for name in ("joint_limit_margin_rad", "knee_extension_margin_rad"):
            margin = getattr(self, name)
            if margin is not None and not (np.isfinite(margin) and margin >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {margin}")
        if self.clip_rad <= 0.0 or self.rate_limit_rad <= 0.0:
            raise ValueError("clip_rad and rate_limit_rad must be > 0")
        nyquist_hz = self.control_rate_hz / 2.0
        if not 0.0 < self.filter_cutoff_hz < nyquist_hz:
            raise ValueError(
                f"filter_cutoff_hz must be in (0, control_rate_hz / 2) = (0, {nyquist_hz}), "
                f"got {self.filter_cutoff_hz}"
            )
        if self.rate_limit_mode not in RATE_LIMIT_MODES:
            raise ValueError(f"rate_limit_mode must be one of {RATE_LIMIT_MODES}, "
                             f"got {self.rate_limit_mode!r}")
        if self.filter_order < 1:
            raise ValueError(f"filter_order must be >= 1, got {self.filter_order}")


def butterworth_coefficients(config: ActionConfig) -> tuple[NDArray, NDArray]:
    """Digital Butterworth low-pass (b, a), a[0] = 1, designed by scipy.signal.butter.

    For the defaults (1st order, 4 Hz at 40 Hz): b = [0.2452, 0.2452], a = [1, -0.5095].
    """
    b, a = scipy.signal.butter(
        config.filter_order, config.filter_cutoff_hz, btype="low", fs=config.control_rate_hz
    )
    return np.asarray(b, dtype=np.float64), np.asarray(a, dtype=np.float64)


def rate_limit(q_target: ArrayLike, current_q: ArrayLike, limit_rad: float) -> NDArray:
    """Clip ``q_target`` to ``current_q +- limit_rad`` (rad), elementwise."""
    q = np.asarray(current_q, dtype=np.float64)
    return np.clip(q_target, q - limit_rad, q + limit_rad)


def joint_target_bounds(config: ActionConfig, joint_range_rad: tuple[ArrayLike, ArrayLike] | None
                        ) -> tuple[NDArray, NDArray] | None:
    """(low, high) PD-target bounds (rad) inside the joint ranges that `config`'s margins
    ask for, or None where it sets none (the paper: targets are not bounded)."""
    margin, knee_margin = config.joint_limit_margin_rad, config.knee_extension_margin_rad
    if margin is None and knee_margin is None:
        return None
    if joint_range_rad is None:
        raise ValueError("joint_limit_margin_rad and knee_extension_margin_rad need the joints' "
                         "ranges (joint_range_rad)")
    low, high = (np.array(bound, np.float64) for bound in joint_range_rad)
    margin = 0.0 if margin is None else margin
    low, high = low + margin, high - margin
    if knee_margin is not None:
        high[KNEE_INDEX_IN_LEG::JOINTS_PER_LEG] += margin - knee_margin
    if np.any(high <= low):
        raise ValueError(f"joint limit margins {margin}, {knee_margin} leave no room in a range")
    return low, high


class ActionPipeline:
    """Stateful clip -> offset -> low-pass -> rate-limit chain for one or a batch of robots.

    The filter runs per joint as a transposed direct-form II recursion in numpy (the form
    scipy.signal.lfilter uses), with coefficients designed once by scipy.signal.butter, so
    a call costs a few small numpy operations. State shape follows ``current_q`` given to
    :meth:`reset`: (12,) for one robot, (n, 12) for a batch.

    Non-finite actions are sanitised before clipping: +-inf becomes +-clip_rad, and a NaN
    entry holds that joint's previous output target (its filter state is left untouched, as if
    the step were skipped for that joint); the held target is still rate limited. Finite but
    huge values are ordinary out-of-range actions and are clipped. ``last_num_sanitised``
    counts the non-finite entries of the last call.
    """

    def __init__(self, config: ActionConfig = ActionConfig(), num_joints: int = NUM_JOINTS,
                 joint_range_rad: tuple[ArrayLike, ArrayLike] | None = None):
        if len(config.offset_pose_rad) != num_joints:
            raise ValueError(
                f"offset_pose_rad has {len(config.offset_pose_rad)} entries, "
                f"num_joints is {num_joints}"
            )
        self.config = config
        self.num_joints = num_joints
        self.offset_pose_rad = np.asarray(config.offset_pose_rad, dtype=np.float64)
        self.b, self.a = butterworth_coefficients(config)
        self._target_bounds = joint_target_bounds(config, joint_range_rad)
        self._zi_unit = scipy.signal.lfilter_zi(self.b, self.a)  # steady state for input 1
        self._state: NDArray | None = None  # (order, *batch, num_joints)
        self._prev_target: NDArray | None = None
        self.last_num_sanitised = 0

    def reset(self, current_q: ArrayLike) -> None:
        """Start the filter in steady state at the measured joint angles ``current_q`` (rad).

        The initial filter state is lfilter_zi(b, a) scaled by current_q, so a constant input
        equal to current_q passes through unchanged; the previous target becomes current_q.
        """
        q = np.array(current_q, dtype=np.float64)
        if q.shape[-1] != self.num_joints:
            raise ValueError(f"current_q must end in {self.num_joints} joints, got {q.shape}")
        self._state = self._zi_unit.reshape((-1,) + (1,) * q.ndim) * q
        self._prev_target = q
        self.last_num_sanitised = 0

    def reset_row(self, index: int, current_q: ArrayLike) -> None:
        """Robot `index` of a batch restarts as `reset` starts one, at `current_q` (rad)."""
        if self._state is None or self._prev_target.ndim != 2:
            raise RuntimeError("reset_row needs a batch: reset with current_q of shape (n, 12)")
        q = np.array(current_q, dtype=np.float64)
        self._state[:, index] = self._zi_unit.reshape(-1, 1) * q
        self._prev_target[index] = q

    def _filter(self, x: NDArray, hold: NDArray | None) -> NDArray:
        """One transposed direct-form II step per joint; ``hold`` joints (if any) keep their
        state."""
        state = self._state
        y = self.b[0] * x + state[0]
        new_state = np.empty_like(state)
        order = len(self.a) - 1
        for i in range(order):
            carry = state[i + 1] if i + 1 < order else 0.0
            new_state[i] = self.b[i + 1] * x - self.a[i + 1] * y + carry
        self._state = new_state if hold is None else np.where(hold, state, new_state)
        return y

    def __call__(self, action: ArrayLike, current_q: ArrayLike) -> NDArray:
        """Map a policy action (rad, shape of the reset state) to PD joint targets (rad).

        ``current_q`` is the measured joint angle (rad) used by the rate limit.
        """
        if self._state is None:
            raise RuntimeError("ActionPipeline.reset(current_q) must be called first")
        cfg = self.config
        act = np.asarray(action, dtype=np.float64)
        if act.shape != self._prev_target.shape:
            raise ValueError(f"action shape {act.shape} != state shape {self._prev_target.shape}")
        is_nan = np.isnan(act)
        any_nan = bool(is_nan.any())
        self.last_num_sanitised = int(np.count_nonzero(~np.isfinite(act)))
        command = np.clip(np.where(is_nan, 0.0, act) if any_nan else act,
                          -cfg.clip_rad, cfg.clip_rad)
        command += self.offset_pose_rad
        if cfg.enable_filter:
            command = self._filter(command, is_nan if any_nan else None)
        target = np.where(is_nan, self._prev_target, command) if any_nan else command
        if cfg.enable_rate_limit and cfg.rate_limit_mode == "control_step":
            target = rate_limit(target, current_q, cfg.rate_limit_rad)
        if self._target_bounds is not None:
            target = np.clip(target, *self._target_bounds)
        self._prev_target = target
        return target
