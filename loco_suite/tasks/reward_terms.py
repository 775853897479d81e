"""The reward of one control step: the built-in terms (`REWARD_TERMS`) and the user's
(`RewardConfig.extra_terms`), weighted and scaled by the control period (paper Eq. reward).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from loco_suite.tasks.reward_extras import import_term
from loco_suite.tasks.rewards import (
    DEFAULT_REWARD_CONFIG,
    WEIGHT_PREFIX,
    RewardConfig,
    Value,
    as_value,
    clearance_reward,
    contact_reward,
    energy_reward,
    heading_reward,
    joint_limit_reward,
    stability_reward,
    velocity_reward,
)


class RewardInputs(NamedTuple):
    """What every reward term may read at one control step (world frame, SI units), with
    optional leading batch dimensions; the clearance and joint-limit inputs may be None.
    Immutable; a named tuple, built at every step (a frozen dataclass costs ~3x more)."""

    displacement_xy: ArrayLike
    target_xy: ArrayLike
    up_xy: ArrayLike
    ground_fraction: ArrayLike
    ref_contacts: ArrayLike
    torque: ArrayLike
    joint_vel: ArrayLike
    heading_xy: ArrayLike | None = None
    foot_z: ArrayLike | None = None
    terrain_z: ArrayLike | None = None
    joint_pos: ArrayLike | None = None
    joint_range_rad: tuple[ArrayLike, ArrayLike] | None = None

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The leading batch dimensions (() for one env)."""
        return np.shape(self.target_xy)[:-1]


@dataclass(frozen=True)
class RewardTerm:
    """A built-in term: ``function(inputs, config, weight, scale)`` is ``weight * r * scale``;
    ``optional`` terms (not in the paper) skip at weight 0."""

    function: Callable[..., Value]
    optional: bool = False


def _heading_term(inputs: RewardInputs, config: RewardConfig, weight: float,
                  scale: float) -> Value:
    if inputs.heading_xy is None:
        raise ValueError("w_heading > 0 needs heading_xy, the trunk's x axis in world xy")
    return heading_reward(inputs.heading_xy, inputs.target_xy, weight=weight, scale=scale)


def _clearance_term(inputs: RewardInputs, config: RewardConfig, weight: float,
                    scale: float) -> Value:
    if inputs.foot_z is None or inputs.terrain_z is None:
        raise ValueError("w_clearance > 0 needs clearance inputs foot_z and terrain_z")
    return clearance_reward(inputs.foot_z, inputs.terrain_z, inputs.ref_contacts, config,
                            weight=weight, scale=scale)


def _joint_limit_term(inputs: RewardInputs, config: RewardConfig, weight: float,
                      scale: float) -> Value:
    if inputs.joint_pos is None or inputs.joint_range_rad is None:
        raise ValueError("w_joint_limit > 0 needs joint_pos and joint_range_rad")
    return joint_limit_reward(inputs.joint_pos, inputs.joint_range_rad,
                              config.joint_limit_soft_margin_rad, weight=weight, scale=scale)


# The built-in terms of Eq. reward (then the three not in the paper), in the order reported.
REWARD_TERMS: Mapping[str, RewardTerm] = MappingProxyType({
    "velocity": RewardTerm(lambda inputs, config, weight, scale: velocity_reward(
        inputs.displacement_xy, inputs.target_xy, config, weight=weight, scale=scale)),
    "stability": RewardTerm(lambda inputs, config, weight, scale: stability_reward(
        inputs.up_xy, config.stability_mode, weight=weight, scale=scale)),
    "contact": RewardTerm(lambda inputs, config, weight, scale: contact_reward(
        inputs.ground_fraction, inputs.ref_contacts, weight=weight, scale=scale)),
    "energy": RewardTerm(lambda inputs, config, weight, scale: energy_reward(
        inputs.torque, inputs.joint_vel, weight=weight, scale=scale)),
    "heading": RewardTerm(_heading_term, optional=True),
    "clearance": RewardTerm(_clearance_term, optional=True),
    "joint_limit": RewardTerm(_joint_limit_term, optional=True),
})
_WEIGHT_FIELDS = {name: WEIGHT_PREFIX + name for name in REWARD_TERMS}
"""Each built-in term's weight field, named once rather than at every step."""


def reward_terms(inputs: RewardInputs,
                 config: RewardConfig = DEFAULT_REWARD_CONFIG) -> dict[str, Value]:
    """Weighted reward terms of paper Eq. reward, each ``weight * value * control_dt_s``.
    :data:`REWARD_TERMS` in order (optional ones only at weight > 0), then the extra terms."""
    scale = config.control_dt_s
    terms: dict[str, Value] = {}
    for name, term in REWARD_TERMS.items():
        weight = getattr(config, _WEIGHT_FIELDS[name])
        if not (term.optional and weight == 0.0):
            terms[name] = term.function(inputs, config, weight, scale)
    for name, (function, weight) in config.extra_terms:
        if weight == 0.0:
            continue
        if isinstance(function, str):
            function = import_term(function)
        value = np.asarray(function(inputs, config), dtype=np.float64)  # floats: (n,) too
        terms[name] = as_value(weight * np.broadcast_to(value, inputs.batch_shape) * scale)
    return terms


def total(terms: dict[str, Value]) -> Value:
    """Sum of the weighted terms returned by :func:`reward_terms` (the scalar reward r_t)."""
    return sum(terms.values(), 0.0)
