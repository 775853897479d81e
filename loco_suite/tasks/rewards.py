"""Reward terms of the perceptive-locomotion task (paper Sec. "Reward Design", Eq. reward).

r_t = (w_v r_v + w_s r_s + w_f r_f + w_e r_e) * dt_control, as the authors' code; summed by
loco_suite.tasks.reward_terms. Pure functions over leading batch dimensions; each term's
arithmetic is one call of the compiled `_rewards` kernel over all rows, which also applies the
step's weighting, (weight * r) * scale, when given one (r itself by default).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from loco_suite.tasks import _rewards
from loco_suite.tasks.reward_extras import ExtraTerms, normalise_extra_terms

StabilityMode = Literal["norm", "signed_sum"]
STABILITY_MODES: tuple[str, ...] = ("norm", "signed_sum")
NUM_LEGS = 4
# Below this target norm (m or m/s) the target direction is undefined and r_v = 0.
MIN_TARGET_NORM = 1e-9

Value = float | NDArray[np.float64]
WEIGHT_PREFIX = "w_"
"""Built-in term `name` has its weight in `RewardConfig.w_<name>`."""


@dataclass(frozen=True)
class RewardConfig:
    """Reward weights and shape parameters; defaults are the paper's training values.

    Attributes:
        w_velocity, w_stability, w_contact, w_energy: the paper's w_v, w_s, w_f, w_e.
        c_alpha, c_beta: under-speed Gaussian and over-speed bump widths (paper: 4^2, 5^2).
        overshoot_band: overshoot where r_v hits 0; the code's 1/sqrt(c_beta), not paper 1/c_beta.
        overshoot_penalty: slope k of an extra -k max(diff, 0) in r_v (0 = the paper).
        stability_mode: "norm" (paper, every tilt alike) or "signed_sum" (authors' code).
        w_heading, w_clearance, w_joint_limit: terms not in the paper (0 = off).
        clearance_samples: samples over the look-ahead (spacing < the 6 cm hurdle bar).
        extra_terms: user terms, name -> (function or "module:function", weight), in order.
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
                f"stability_mode must be one of {STABILITY_MODES}, got {self.stability_mode!r}")
        if self.c_alpha <= 0.0 or self.c_beta <= 0.0:
            raise ValueError("c_alpha and c_beta must be > 0")
        if self.control_dt_s <= 0.0:
            raise ValueError(f"control_dt_s must be > 0, got {self.control_dt_s}")
        bump_zero = 1.0 / np.sqrt(self.c_beta)
        if not 0.0 <= self.overshoot_band <= bump_zero:
            raise ValueError(f"overshoot_band must be in [0, 1/sqrt(c_beta)] = [0, {bump_zero:g}], "
                             f"got {self.overshoot_band}")
        for name in ("overshoot_penalty", "w_heading", "w_clearance", "w_joint_limit",
                     "joint_limit_soft_margin_rad"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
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


def _rows(*values: ArrayLike) -> tuple[tuple[int, ...], list[NDArray[np.float64]]]:
    """The common batch shape of `values` (..., k_i) and each as a C-contiguous float64
    array over it: the kernels' (n, k_i) rows."""
    arrays = [np.ascontiguousarray(value, dtype=np.float64) for value in values]
    batch = arrays[0].shape[:-1]
    for array in arrays[1:]:
        if array.shape[:-1] != batch:
            batch = np.broadcast_shapes(*(array.shape[:-1] for array in arrays))
            return batch, [np.ascontiguousarray(np.broadcast_to(array, batch + array.shape[-1:]))
                           for array in arrays]
    return batch, arrays


def as_value(x: NDArray[np.float64]) -> Value:
    """Return a Python float for 0-d results and the array otherwise."""
    return float(x) if x.ndim == 0 else x


def velocity_reward(displacement_xy: ArrayLike, target_xy: ArrayLike,
                    config: RewardConfig = DEFAULT_REWARD_CONFIG, *, weight: float = 1.0,
                    scale: float = 1.0) -> Value:
    """Velocity-tracking reward r_v (paper Eq. for r^t_v, code's d_tgt - 1), 1 at exact tracking.
    diff = d.t/|t|^2 - 1: Gaussian exp(-c_alpha diff^2) below 0, bump
    exp(1 - 1/(1 - c_beta diff^2)) up to overshoot_band, then 0, less overshoot_penalty
    max(diff, 0); 0 for |t| ~ 0."""
    batch, (d, t) = _rows(displacement_xy, target_xy)
    out = np.empty(batch)
    _rewards.velocity(d, t, out, config.c_alpha, config.c_beta, config.overshoot_band,
                      config.overshoot_penalty, weight, scale)
    return as_value(out)


def stability_reward(up_xy: ArrayLike, mode: StabilityMode = "norm", *,
                     weight: float = 1.0, scale: float = 1.0) -> Value:
    """Orientation penalty r_s (paper Eq. for r^t_s), <= 0, from ``up_xy`` = (R20, R21).
    "norm": -||(R20, R21)|| = -sin(tilt) (paper); "signed_sum": -|R20 + R21| (authors' code)."""
    if mode not in STABILITY_MODES:
        raise ValueError(f"mode must be one of {STABILITY_MODES}, got {mode!r}")
    batch, (u,) = _rows(up_xy)
    out = np.empty(batch)
    _rewards.stability(u, out, mode == "signed_sum", weight, scale)
    return as_value(out)


def contact_reward(ground_fraction: ArrayLike, ref_contacts: ArrayLike, *,
                   weight: float = 1.0, scale: float = 1.0) -> Value:
    """Contact-imitation reward r_f = sum_i g_i f_ref_i / 4 (paper Eq. for r^t_f, code variant).
    g: fraction of substeps each foot touched ground (code's (dt - air_time)/dt); f_ref: +-1."""
    batch, (g, f) = _rows(ground_fraction, ref_contacts)
    if g.shape[-1] != NUM_LEGS or f.shape[-1] != NUM_LEGS:
        raise ValueError(f"last axis must hold {NUM_LEGS} feet, got {g.shape} and {f.shape}")
    out = np.empty(batch)
    _rewards.contact(g, f, out, weight, scale)
    return as_value(out)


def energy_reward(torque: ArrayLike, joint_vel: ArrayLike, *, weight: float = 1.0,
                  scale: float = 1.0) -> Value:
    """Energy penalty r_e = -|tau . qdot| (paper Eq. for r^t_e), in W, from N m and rad/s."""
    batch, (tau, qdot) = _rows(torque, joint_vel)
    out = np.empty(batch)
    _rewards.energy(tau, qdot, out, weight, scale)
    return as_value(out)


def heading_reward(heading_xy: ArrayLike, target_xy: ArrayLike, *, weight: float = 1.0,
                   scale: float = 1.0) -> Value:
    """Heading penalty r_h = -|angle from trunk x axis (R00, R10) to target| (rad), not in paper.
    0 where the target is (almost) zero, as r_v."""
    batch, (h, t) = _rows(heading_xy, target_xy)
    out = np.empty(batch)
    _rewards.heading(h, t, out, weight, scale)
    return as_value(out)


def clearance_points(foot_xy: ArrayLike, heading_xy: ArrayLike,
                     config: RewardConfig = DEFAULT_REWARD_CONFIG) -> NDArray[np.float64]:
    """World xy (..., 4, 1 + samples, 2) where :func:`clearance_reward` reads the terrain.
    Index 0 is under each foot, then evenly up to ``clearance_lookahead_m`` along the heading."""
    feet = np.asarray(foot_xy, dtype=np.float64)
    h = np.asarray(heading_xy, dtype=np.float64)
    h = h / np.maximum(np.linalg.norm(h, axis=-1, keepdims=True), MIN_TARGET_NORM)
    n = config.clearance_samples
    s = np.linspace(0.0, config.clearance_lookahead_m, n + 1)
    return feet[..., :, None, :] + s[:, None] * h[..., None, None, :]


def clearance_reward(foot_z: ArrayLike, terrain_z: ArrayLike, ref_contacts: ArrayLike,
                     config: RewardConfig = DEFAULT_REWARD_CONFIG, *, weight: float = 1.0,
                    scale: float = 1.0) -> Value:
    """Swing-foot clearance bonus r_c in [0, 1] (not in the paper): mean over feet of
    clip((z - top) / margin, 0, 1) for swing feet facing a rise; 0 on flat ground and in stance.
    """
    z = np.asarray(foot_z, dtype=np.float64)
    terrain = np.asarray(terrain_z, dtype=np.float64)
    if z.shape[-1:] != (NUM_LEGS,) or terrain.shape[:-1] != z.shape or terrain.shape[-1] < 1:
        raise ValueError(f"need foot_z (..., {NUM_LEGS}) and terrain_z (..., {NUM_LEGS}, n), "
                         f"got {z.shape} and {terrain.shape}")
    batch, (z, f) = _rows(z, ref_contacts)
    if batch != terrain.shape[:-2]:
        terrain = np.broadcast_to(terrain, batch + terrain.shape[-2:])
    out = np.empty(batch)
    _rewards.clearance(z, np.ascontiguousarray(terrain), f, out, config.clearance_rise_m,
                       config.clearance_margin_m, weight, scale)
    return as_value(out)


def joint_limit_reward(joint_pos: ArrayLike, joint_range_rad: tuple[ArrayLike, ArrayLike],
                       soft_margin_rad: float, *, weight: float = 1.0,
                       scale: float = 1.0) -> Value:
    """Joint-range penalty r_q = -sum_j max(lo_j + m - q_j, q_j - hi_j + m, 0) (rad), <= 0,
    with m = ``soft_margin_rad`` (not in the paper)."""
    batch, (q,) = _rows(joint_pos)
    low, high = (np.ascontiguousarray(np.broadcast_to(np.asarray(bound, dtype=np.float64),
                                                      q.shape[-1:])) for bound in joint_range_rad)
    out = np.empty(batch)
    _rewards.joint_limit(q, low, high, out, soft_margin_rad, weight, scale)
    return as_value(out)
