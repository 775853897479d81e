"""Reward terms of the perceptive-locomotion task (paper Sec. "Reward Design", Eq. reward):
their weights and shapes (`RewardConfig`) and each term's maths.

The total reward is ``r_t = (w_v r_v + w_s r_s + w_f r_f + w_e r_e) * dt_control``: the paper's
weighted sum (Eq. reward), multiplied by the control period as the authors' code does; the
terms are summed by loco_suite.tasks.reward_terms. Every function is pure and accepts leading
batch dimensions; the last axis holds the per-sample vector (xy components, four feet or
twelve joints). Built-in term ``name`` is weighted by the field ``w_<name>``.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks.reward_extras import ExtraTerms, normalise_extra_terms

StabilityMode = Literal["norm", "signed_sum"]
STABILITY_MODES: tuple[str, ...] = ("norm", "signed_sum")
NUM_LEGS = 4
# Below this target-displacement norm (m, or m/s if velocities are passed) the target direction
# is undefined and the velocity reward is 0.
MIN_TARGET_NORM = 1e-9

Value = float | NDArray[np.float64]
WEIGHT_PREFIX = "w_"
"""Built-in term `name` has its weight in `RewardConfig.w_<name>`."""


@dataclass(frozen=True)
class RewardConfig:
    """Reward weights and shape parameters; defaults are the paper's training values.

    Attributes:
        w_velocity: weight w_v of the velocity-tracking term.
        w_stability: weight w_s of the orientation ("shake") penalty.
        w_contact: weight w_f of the contact-imitation term.
        w_energy: weight w_e of the mechanical-power penalty.
        c_alpha: width of the under-speed Gaussian, exp(-c_alpha d^2) (paper: 16 = 4^2).
        c_beta: width of the over-speed bump, exp(1 - 1/(1 - c_beta d^2)) (paper: 25 = 5^2).
        overshoot_band: relative overshoot beyond which r_v = 0. The paper writes the bound
            as 1/c_beta (0.04), but the bump only reaches zero at 1/sqrt(c_beta) = 0.2, which is
            the authors' code value; using 0.2 keeps r_v continuous. Must be <= 1/sqrt(c_beta).
        overshoot_penalty: slope k of an extra term -k max(diff, 0) in r_v (0 = the paper).
            The paper's r_v is exactly 0 beyond 20 % overshoot, so a policy that settles on one
            fast trot gets no gradient towards a slower command; this keeps one. It leaves the
            under-speed side (and so the start of training) as the paper has it.
        stability_mode: "norm" (default) is the paper's r_s = -||(R20, R21)||, i.e. minus the
            sine of the body's tilt. "signed_sum" is the authors' code, -|R20 + R21|, in which a
            tilt with R20 = -R21 (a combined roll and pitch) goes unpunished. The paper's form is
            the default because it penalises every tilt direction equally.
        control_dt_s: control period (s) multiplying every weighted term (40 Hz policy).
        w_heading: weight of a heading penalty, minus the angle (rad) between the trunk's
            heading and the target direction (0 = the paper, which has none). The velocity
            term scores only where the base goes, so a trunk turned 20-35 deg off its course
            costs nothing until the drift builds up; this makes the heading itself count.
        w_clearance: weight of a swing-foot clearance bonus before rises (0 = the paper, which
            has none); see :func:`clearance_reward`. The paper's terms never say how high a
            foot must swing, and the shipped policy swings ~7 cm at 2 Hz, under a 9 cm hurdle.
        clearance_lookahead_m: how far ahead of each foot, along the trunk's heading, the
            terrain is sampled for a rise (about one swing's foot travel at 0.6 m/s, 2 Hz).
        clearance_samples: evenly spaced samples over the look-ahead (spacing must stay under
            the narrowest obstacle, the 6 cm hurdle bar, so none is stepped over unseen).
        clearance_rise_m: a rise ahead counts when it is at least this much above the ground
            under the foot (so flat ground and small bumps give no bonus).
        clearance_margin_m: height above the rise's top at which the bonus saturates.
        w_joint_limit: weight of a joint-range penalty (0 = the paper, which has none); see
            :func:`joint_limit_reward`. The paper states that the joints stay within their
            hardware ranges, but no term asks for it, and the shipped policies drive the rear
            knees past their stops on stairs.
        joint_limit_soft_margin_rad: how far inside each joint's range the penalty begins.
        extra_terms: user-defined terms after the built-in ones, name -> (function, weight):
            a function ``(RewardInputs, RewardConfig) -> value`` or its "module:function" path
            (for JSON task kwargs) and a finite weight; weight 0 skips the term. Given as a
            mapping (or pairs); stored as (name, (function, weight)) pairs, in order.
    """

    w_velocity: float = 1.0
    w_stability: float = 1.5
    w_contact: float = 2.0
    w_energy: float = 1e-4
    c_alpha: float = 16.0
    c_beta: float = 25.0
    overshoot_band: float = 0.2
    overshoot_penalty: float = 0.0
    stability_mode: StabilityMode = "norm"
    control_dt_s: float = 0.025
    w_heading: float = 0.0
    w_clearance: float = 0.0
    clearance_lookahead_m: float = 0.15
    clearance_samples: int = 3
    clearance_rise_m: float = 0.02
    clearance_margin_m: float = 0.03
    w_joint_limit: float = 0.0
    joint_limit_soft_margin_rad: float = 0.03
    extra_terms: ExtraTerms = ()

    def __post_init__(self) -> None:
        extra = ()
        if self.extra_terms:
            extra = normalise_extra_terms(self.extra_terms, builtin_weights())
        object.__setattr__(self, "extra_terms", extra)
        if self.stability_mode not in STABILITY_MODES:
            raise ValueError(
                f"stability_mode must be one of {STABILITY_MODES}, got {self.stability_mode!r}"
            )
        if self.c_alpha <= 0.0 or self.c_beta <= 0.0:
            raise ValueError("c_alpha and c_beta must be > 0")
        bump_zero = 1.0 / np.sqrt(self.c_beta)
        if not 0.0 <= self.overshoot_band <= bump_zero:
            raise ValueError(
                f"overshoot_band must be in [0, 1/sqrt(c_beta)] = [0, {bump_zero:g}], "
                f"got {self.overshoot_band}"
            )
        if not (np.isfinite(self.overshoot_penalty) and self.overshoot_penalty >= 0.0):
            raise ValueError(
                f"overshoot_penalty must be finite and >= 0, got {self.overshoot_penalty}")
        if self.control_dt_s <= 0.0:
            raise ValueError(f"control_dt_s must be > 0, got {self.control_dt_s}")
        if not (np.isfinite(self.w_heading) and self.w_heading >= 0.0):
            raise ValueError(f"w_heading must be finite and >= 0, got {self.w_heading}")
        if not (np.isfinite(self.w_clearance) and self.w_clearance >= 0.0):
            raise ValueError(f"w_clearance must be finite and >= 0, got {self.w_clearance}")
        if not (np.isfinite(self.w_joint_limit) and self.w_joint_limit >= 0.0):
            raise ValueError(f"w_joint_limit must be finite and >= 0, got {self.w_joint_limit}")
        if not (np.isfinite(self.joint_limit_soft_margin_rad)
                and self.joint_limit_soft_margin_rad >= 0.0):
            raise ValueError(f"joint_limit_soft_margin_rad must be finite and >= 0, got "
                             f"{self.joint_limit_soft_margin_rad}")
        for name in ("clearance_lookahead_m", "clearance_rise_m", "clearance_margin_m"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if self.clearance_samples < 1:
            raise ValueError(f"clearance_samples must be >= 1, got {self.clearance_samples}")


DEFAULT_REWARD_CONFIG = RewardConfig()


def builtin_weights() -> dict[str, str]:
    """Each built-in term's name -> the `RewardConfig` field of its weight."""
    return {f.name.removeprefix(WEIGHT_PREFIX): f.name for f in fields(RewardConfig)
            if f.name.startswith(WEIGHT_PREFIX)}


def _norm(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Euclidean norm over the last axis: `np.linalg.norm(x, axis=-1)`'s arithmetic (for real
    x), without its argument handling (a few us per call, in every control step)."""
    return np.sqrt(np.add.reduce(x * x, axis=-1))


def as_value(x: NDArray[np.float64]) -> Value:
    """Return a Python float for 0-d results and the array otherwise."""
    return float(x) if x.ndim == 0 else x


def velocity_reward(
    displacement_xy: ArrayLike,
    target_xy: ArrayLike,
    config: RewardConfig = DEFAULT_REWARD_CONFIG,
) -> Value:
    """Velocity-tracking reward r_v (paper Eq. for r^t_v; code variant of d_tgt).

    With t the target and d the measured base displacement over the control step (both (..., 2)
    in the same frame; velocities work equally since only ratios enter):
    proj = d.t/|t| and diff = (proj - |t|)/|t|, the relative speed error along the target.
    The paper's d_tgt = t.d/|t|^2 is proj/|t|; the "- 1" offset (the authors' code) centres the
    reward at exact tracking.

    r_v = exp(-c_alpha diff^2) if diff < 0; exp(1 - 1/(1 - c_beta diff^2)) if
    0 <= diff < overshoot_band; 0 otherwise; minus overshoot_penalty * max(diff, 0)
    (not in the paper; 0 by default). r_v = 1 at diff = 0. Where |t| < MIN_TARGET_NORM
    (a zero command) the direction is undefined and r_v = 0; NaN is never produced for finite
    inputs.
    """
    d = np.asarray(displacement_xy, dtype=np.float64)
    t = np.asarray(target_xy, dtype=np.float64)
    t_norm = _norm(t)
    valid = t_norm >= MIN_TARGET_NORM
    safe_norm = np.where(valid, t_norm, 1.0)
    proj = np.add.reduce(d * t, axis=-1) / safe_norm
    diff = (proj - t_norm) / safe_norm

    under = diff < 0.0
    over = (diff >= 0.0) & (diff < config.overshoot_band)
    gauss = np.exp(-config.c_alpha * np.square(np.where(under, diff, 0.0)))
    # 1 - c_beta diff^2 > 0 inside the band because overshoot_band <= 1/sqrt(c_beta).
    denom = 1.0 - config.c_beta * np.square(np.where(over, diff, 0.0))
    bump = np.exp(1.0 - 1.0 / denom)
    reward = np.where(under, gauss, np.where(over, bump, 0.0))
    if config.overshoot_penalty > 0.0:
        reward = reward - config.overshoot_penalty * np.maximum(diff, 0.0)
    return as_value(np.where(valid, reward, 0.0))


def stability_reward(up_xy: ArrayLike, mode: StabilityMode = "norm") -> Value:
    """Orientation penalty r_s (paper Eq. for r^t_s), <= 0.

    ``up_xy`` (..., 2) holds (R20, R21), see `orientation.tilt_components`. The paper's selection
    matrix is read as picking row 2, columns 0 and 1 of R (as the authors' code does);
    ||(R20, R21)|| = sin(tilt) is also the norm of the body z axis's world x, y components.

    mode "norm": -||(R20, R21)|| (paper). mode "signed_sum": -|R20 + R21| (authors' code).
    """
    u = np.asarray(up_xy, dtype=np.float64)
    if mode == "norm":
        return as_value(-_norm(u))
    if mode == "signed_sum":
        return as_value(-np.abs(u[..., 0] + u[..., 1]))
    raise ValueError(f"mode must be one of {STABILITY_MODES}, got {mode!r}")


def contact_reward(ground_fraction: ArrayLike, ref_contacts: ArrayLike) -> Value:
    """Contact-imitation reward r_f = sum_i g_i f_ref_i / 4 (paper Eq. for r^t_f, code variant).

    ``ground_fraction`` (..., 4) is the fraction of the control step's physics substeps each
    foot touched the ground, in [0, 1] (the code's (dt - air_time)/dt); ``ref_contacts`` (..., 4)
    is the CPG reference, +1 stance / -1 swing. The paper writes f_ref . f / 4 with f in
    {-1, 1}; with the code's fraction a foot in the air scores 0, a foot on the ground scores
    +1/4 in reference stance and -1/4 in reference swing. Range [-1, 1].
    """
    g = np.asarray(ground_fraction, dtype=np.float64)
    f = np.asarray(ref_contacts, dtype=np.float64)
    if g.shape[-1] != NUM_LEGS or f.shape[-1] != NUM_LEGS:
        raise ValueError(f"last axis must hold {NUM_LEGS} feet, got {g.shape} and {f.shape}")
    return as_value(np.add.reduce(g * f, axis=-1) / NUM_LEGS)


def energy_reward(torque: ArrayLike, joint_vel: ArrayLike) -> Value:
    """Energy penalty r_e = -|tau . qdot| (paper Eq. for r^t_e), in W, <= 0.

    ``torque`` (..., 12) in N m and ``joint_vel`` (..., 12) in rad/s: minus the absolute
    net mechanical power of the joints.
    """
    tau = np.asarray(torque, dtype=np.float64)
    qdot = np.asarray(joint_vel, dtype=np.float64)
    return as_value(-np.abs(np.add.reduce(tau * qdot, axis=-1)))


def heading_reward(heading_xy: ArrayLike, target_xy: ArrayLike) -> Value:
    """Heading penalty r_h = -|angle from the trunk's heading to the target| (rad), in [-pi, 0].

    ``heading_xy`` (..., 2) is the trunk's x axis in the world xy plane (R00, R10) and
    ``target_xy`` (..., 2) the target displacement, same frame. Not in the paper. 0 where the
    target is (almost) zero, as r_v.
    """
    h = np.asarray(heading_xy, dtype=np.float64)
    t = np.asarray(target_xy, dtype=np.float64)
    cross = h[..., 0] * t[..., 1] - h[..., 1] * t[..., 0]
    dot = np.sum(h * t, axis=-1)
    valid = _norm(t) >= MIN_TARGET_NORM
    return as_value(np.where(valid, -np.abs(np.arctan2(cross, dot)), 0.0))


def clearance_points(foot_xy: ArrayLike, heading_xy: ArrayLike,
                     config: RewardConfig = DEFAULT_REWARD_CONFIG) -> NDArray[np.float64]:
    """World xy (..., 4, 1 + samples, 2) where :func:`clearance_reward` reads the terrain.

    Index 0 is under each foot; then ``clearance_samples`` points spaced evenly up to
    ``clearance_lookahead_m`` ahead along the (normalised) trunk heading ``heading_xy`` (..., 2).
    """
    feet = np.asarray(foot_xy, dtype=np.float64)
    h = np.asarray(heading_xy, dtype=np.float64)
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), MIN_TARGET_NORM)
    n = config.clearance_samples
    s = np.linspace(0.0, config.clearance_lookahead_m, n + 1)
    return feet[..., :, None, :] + s[:, None] * h[..., None, None, :]


def clearance_reward(foot_z: ArrayLike, terrain_z: ArrayLike, ref_contacts: ArrayLike,
                     config: RewardConfig = DEFAULT_REWARD_CONFIG) -> Value:
    """Swing-foot clearance bonus r_c in [0, 1] (not in the paper; a trot, two feet in swing,
    reaches at most 0.5).

    ``foot_z`` (..., 4) is each foot's lowest point (m); ``terrain_z`` (..., 4, 1 + samples) the
    terrain height at :func:`clearance_points` (under the foot first); ``ref_contacts`` (..., 4)
    the CPG reference (+1 stance, -1 swing). A foot in reference swing whose look-ahead holds a
    rise at least ``clearance_rise_m`` above the ground under it scores
    clip((z - top) / clearance_margin_m, 0, 1), top the highest sample; r_c is the sum over feet
    / 4. Zero on flat ground, going down and in stance, so it only asks for a higher swing
    where one is needed.
    """
    z = np.asarray(foot_z, dtype=np.float64)
    terrain = np.asarray(terrain_z, dtype=np.float64)
    swing = np.asarray(ref_contacts, dtype=np.float64) < 0.0
    if z.shape[-1] != NUM_LEGS or terrain.shape[:-1] != z.shape:
        raise ValueError(f"need foot_z (..., {NUM_LEGS}) and terrain_z (..., {NUM_LEGS}, n), "
                         f"got {z.shape} and {terrain.shape}")
    top = terrain.max(axis=-1)
    rise = (top - terrain[..., 0]) >= config.clearance_rise_m
    above = np.clip((z - top) / config.clearance_margin_m, 0.0, 1.0)
    return as_value(np.sum(np.where(swing & rise, above, 0.0), axis=-1) / NUM_LEGS)


def joint_limit_reward(joint_pos: ArrayLike, joint_range_rad: tuple[ArrayLike, ArrayLike],
                       soft_margin_rad: float) -> Value:
    """Joint-range penalty r_q = -sum_j max(lo_j + m - q_j, q_j - hi_j + m, 0) (rad), <= 0
    (not in the paper): how far the joints (..., 12) are inside the last ``soft_margin_rad``
    m of their ranges (lo, hi) or beyond them, summed; 0 everywhere else in the range."""
    q = np.asarray(joint_pos, dtype=np.float64)
    low, high = (np.asarray(bound, dtype=np.float64) for bound in joint_range_rad)
    excess = np.maximum(np.maximum(low + soft_margin_rad - q, q - high + soft_margin_rad), 0.0)
    return as_value(-np.add.reduce(excess, axis=-1))
