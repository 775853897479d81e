"""Policy-action post-processing into PD joint targets (paper Sec. "Setup of Simulation").

Clip + offset, Butterworth low-pass, then rate limit (the code's order: the limit is the last,
hard bound), as one call of the compiled `_actions` kernel per step. ``rate_limit_mode``
"control_step" applies it once per control step (shipped policies); "physics_step" leaves it
to the actuators every substep, as the authors' code.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import scipy.signal
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks import _actions

NUM_JOINTS = 12
LEG_OFFSET_POSE_RAD = (0.0, 0.67, -1.25)  # hip, thigh, calf; authors' code
NUM_LEGS = 4
JOINTS_PER_LEG = NUM_JOINTS // NUM_LEGS
RateLimitMode = Literal["control_step", "physics_step"]
RATE_LIMIT_MODES: tuple[str, ...] = ("control_step", "physics_step")
_FILTER, _RATE_LIMIT, _BOUNDS = 1, 2, 4  # `_actions.step`'s flags


@dataclass(frozen=True)
class ActionConfig:
    """Action-processing parameters; defaults are the paper's and its code's.

    Attributes:
        offset_pose_rad: pose the clipped actions are added to, 12 joints, FR, FL, RR, RL.
        rate_limit_rad: bound on |q_target - q_measured|.
        joint_limit_margin_rad: keep PD targets this far inside the joint ranges (None: paper).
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

    def __post_init__(self) -> None:
        margin = self.joint_limit_margin_rad
        if margin is not None and not (np.isfinite(margin) and margin >= 0.0):
            raise ValueError(f"joint_limit_margin_rad must be finite and >= 0, got {margin}")
        if self.clip_rad <= 0.0 or self.rate_limit_rad <= 0.0:
            raise ValueError("clip_rad and rate_limit_rad must be > 0")
        nyquist_hz = self.control_rate_hz / 2.0
        if not 0.0 < self.filter_cutoff_hz < nyquist_hz:
            raise ValueError(
                f"filter_cutoff_hz must be in (0, control_rate_hz / 2) = (0, {nyquist_hz}), "
                f"got {self.filter_cutoff_hz}")
        if self.rate_limit_mode not in RATE_LIMIT_MODES:
            raise ValueError(f"rate_limit_mode must be one of {RATE_LIMIT_MODES}, "
                             f"got {self.rate_limit_mode!r}")
        if self.filter_order < 1:
            raise ValueError(f"filter_order must be >= 1, got {self.filter_order}")


def butterworth_coefficients(config: ActionConfig) -> tuple[NDArray, NDArray]:
    """Digital Butterworth low-pass (b, a), a[0] = 1, designed by scipy.signal.butter."""
    b, a = scipy.signal.butter(config.filter_order, config.filter_cutoff_hz, btype="low",
                               fs=config.control_rate_hz)
    return np.asarray(b, dtype=np.float64), np.asarray(a, dtype=np.float64)


def joint_target_bounds(config: ActionConfig, joint_range_rad: tuple[ArrayLike, ArrayLike] | None
                        ) -> tuple[NDArray, NDArray] | None:
    """(low, high) PD-target bounds (rad): the joint ranges less `config`'s margin, or None."""
    margin = config.joint_limit_margin_rad
    if margin is None:
        return None
    if joint_range_rad is None:
        raise ValueError("joint_limit_margin_rad needs the joints' ranges (joint_range_rad)")
    low, high = (np.array(bound, np.float64) + sign * margin
                 for bound, sign in zip(joint_range_rad, (1.0, -1.0), strict=True))
    if np.any(high <= low):
        raise ValueError(f"joint limit margin {margin} leaves no room in a range")
    return low, high


class ActionPipeline:
    """Stateful clip -> offset -> low-pass -> rate-limit chain for one (12,) or (n, 12) robots.

    +-inf clips to +-clip_rad; a NaN joint holds its previous target and filter state.
    ``last_num_sanitised`` counts the last call's non-finite entries.
    """

    def __init__(self, config: ActionConfig = ActionConfig(), num_joints: int = NUM_JOINTS,
                 joint_range_rad: tuple[ArrayLike, ArrayLike] | None = None):
        if len(config.offset_pose_rad) != num_joints:
            raise ValueError(f"offset_pose_rad has {len(config.offset_pose_rad)} entries, "
                             f"num_joints is {num_joints}")
        self.config = config
        self.num_joints = num_joints
        self.offset_pose_rad = np.asarray(config.offset_pose_rad, dtype=np.float64)
        self.b, self.a = butterworth_coefficients(config)
        bounds = joint_target_bounds(config, joint_range_rad)
        self._bounds = np.zeros((2, num_joints)) if bounds is None else np.stack(bounds)
        self._flags = (_FILTER * config.enable_filter + _BOUNDS * (bounds is not None)
                       + _RATE_LIMIT * (config.enable_rate_limit
                                        and config.rate_limit_mode == "control_step"))
        self._zi_unit = scipy.signal.lfilter_zi(self.b, self.a)  # steady state for input 1
        self._state: NDArray | None = None  # (order, *batch, num_joints)
        self._prev_target: NDArray | None = None
        self.last_num_sanitised = 0

    def reset(self, current_q: ArrayLike) -> None:
        """Start the filter in steady state at the measured joint angles ``current_q`` (rad)."""
        q = np.array(current_q, dtype=np.float64)
        if q.shape[-1] != self.num_joints:
            raise ValueError(f"current_q must end in {self.num_joints} joints, got {q.shape}")
        self._state = np.ascontiguousarray(self._zi_unit.reshape((-1,) + (1,) * q.ndim) * q)
        self._prev_target = q
        self.last_num_sanitised = 0

    def reset_row(self, index: int, current_q: ArrayLike) -> None:
        """Robot `index` of a batch restarts as `reset` starts one, at `current_q` (rad)."""
        if self._state is None or self._prev_target.ndim != 2:
            raise RuntimeError("reset_row needs a batch: reset with current_q of shape (n, 12)")
        q = np.array(current_q, dtype=np.float64)
        self._state[:, index] = self._zi_unit.reshape(-1, 1) * q
        self._prev_target[index] = q

    def __call__(self, action: ArrayLike, current_q: ArrayLike) -> NDArray:
        """Map a policy action (rad) to PD joint targets (rad), rate limited about ``current_q``:
        one call of the compiled `_actions.step` for every robot."""
        if self._state is None:
            raise RuntimeError("ActionPipeline.reset(current_q) must be called first")
        act = np.ascontiguousarray(action, dtype=np.float64)
        if act.shape != self._prev_target.shape:
            raise ValueError(f"action shape {act.shape} != state shape {self._prev_target.shape}")
        q = np.asarray(current_q, np.float64)
        if q.shape != act.shape:
            q = np.broadcast_to(q, act.shape)
        q = np.ascontiguousarray(q)
        target = np.empty(act.shape)
        self.last_num_sanitised = _actions.step(
            act, q, self._state, self._prev_target, self.offset_pose_rad, self.b, self.a,
            self._bounds, self.config.clip_rad, self.config.rate_limit_rad, self._flags, target)
        return target
