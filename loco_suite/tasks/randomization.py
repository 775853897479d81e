"""Domain randomisation of the robot's dynamics and sensors, drawn once per episode.

Not in the paper (its Sec. VI future work); off by default. Sensor errors act in the
observations (`SensorErrors`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import mujoco
import numpy as np

Range = tuple[float, float]
MIN_TRUNK_MASS_KG = 1.0
"""The trunk's mass never drops below this (a negative payload range cannot zero it)."""

_RANGES = ("friction_scale", "trunk_added_mass_kg", "link_mass_scale", "motor_strength_scale",
           "kp_scale", "kd_scale", "joint_friction_loss_nm", "armature_scale")
_SCALES = ("friction_scale", "link_mass_scale", "motor_strength_scale", "kp_scale", "kd_scale",
           "armature_scale")
_HALF_WIDTHS = ("trunk_com_offset_m", "imu_bias_rad", "gyro_bias_radps", "heightmap_offset_m",
                "heightmap_drift_mps")
_LATENCIES = ("observation_latency_steps", "action_latency_steps")
_VECTOR_SIZES = {"trunk_com_offset_m": 3, "imu_bias_rad": 2, "gyro_bias_radps": 3}
"""The half-width options drawn per axis (the others are one number per episode)."""


@dataclass(frozen=True)
class Randomization:
    """Ranges (low, high) drawn uniformly per episode, or half-widths v for U(-v, v); None: off.

    Heightmap hole and outlier fractions are per-reading, per-step probabilities; latencies
    are whole physics steps (at most a control step's). `nominal_fraction` of the episodes
    draw nothing (the nominal robot, no biases or latencies; per-step map errors stay).
    """

    friction_scale: Range | None = None
    trunk_added_mass_kg: Range | None = None
    trunk_com_offset_m: float | None = None
    link_mass_scale: Range | None = None
    motor_strength_scale: Range | None = None
    kp_scale: Range | None = None
    kd_scale: Range | None = None
    joint_friction_loss_nm: Range | None = None
    armature_scale: Range | None = None
    imu_bias_rad: float | None = None
    gyro_bias_radps: float | None = None
    heightmap_offset_m: float | None = None
    heightmap_drift_mps: float | None = None
    heightmap_hole_fraction: float = 0.0
    heightmap_outlier_fraction: float = 0.0
    heightmap_outlier_m: float = 0.1
    observation_latency_steps: tuple[int, int] | None = None
    action_latency_steps: tuple[int, int] | None = None
    nominal_fraction: float = 0.0

    def __post_init__(self) -> None:
        for name in _LATENCIES:
            value = getattr(self, name)
            if value is None:
                continue
            if (len(value) != 2 or any(int(v) != v for v in value)
                    or not 0 <= value[0] <= value[1]):
                raise ValueError(f"{name} must be (low, high) whole physics steps with "
                                 f"0 <= low <= high, got {value!r}")
            object.__setattr__(self, name, (int(value[0]), int(value[1])))
        for name in _RANGES:
            value = getattr(self, name)
            if value is None:
                continue
            if len(value) != 2 or not all(math.isfinite(v) for v in value):
                raise ValueError(f"{name} must be (low, high) finite, got {value!r}")
            low, high = float(value[0]), float(value[1])
            if low > high or (name in _SCALES and low <= 0.0) or (name != "trunk_added_mass_kg"
                                                                  and low < 0.0):
                raise ValueError(f"{name} must have 0 <= low <= high (scales > 0), got {value!r}")
            object.__setattr__(self, name, (low, high))
        for name in _HALF_WIDTHS:
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        for name in ("heightmap_hole_fraction", "heightmap_outlier_fraction", "nominal_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if not (math.isfinite(self.heightmap_outlier_m) and self.heightmap_outlier_m >= 0.0):
            raise ValueError(f"heightmap_outlier_m must be finite and >= 0, "
                             f"got {self.heightmap_outlier_m}")

    @property
    def sensor_errors(self) -> bool:
        """Whether any observation error is on (the observations then draw per step)."""
        return bool(self.imu_bias_rad or self.gyro_bias_radps or self.heightmap_offset_m
                    or self.heightmap_drift_mps or self.heightmap_hole_fraction
                    or self.heightmap_outlier_fraction)


def draw_dynamics(config: Randomization, rng: np.random.Generator,
                  num_joints: int) -> dict[str, float | list[float]]:
    """One episode's draws of the options that are on, in field order (none in a nominal one)."""
    draws: dict[str, float | list[float]] = {}
    if config.nominal_fraction and rng.random() < config.nominal_fraction:
        return draws
    for item in dataclasses.fields(config):
        value = getattr(config, item.name)
        if value is None or item.name not in _RANGES + _HALF_WIDTHS + _LATENCIES:
            continue
        if item.name in _LATENCIES:
            draws[item.name] = int(rng.integers(value[0], value[1] + 1))
            continue
        if item.name in _RANGES:
            size = num_joints if item.name == "joint_friction_loss_nm" else None
            drawn = rng.uniform(value[0], value[1], size)
        else:
            size = _VECTOR_SIZES.get(item.name)
            drawn = rng.uniform(-value, value, size)
        draws[item.name] = drawn.tolist() if size else float(drawn)
    return draws


RANDOMISED_MODEL_FIELDS = ("geom_friction", "body_mass", "body_inertia", "body_ipos",
                           "actuator_gainprm", "actuator_biasprm", "actuator_forcerange",
                           "dof_damping", "dof_frictionloss", "dof_armature", "jnt_actfrcrange")
"""The compiled model's arrays that `apply_dynamics` changes."""
NominalDynamics = dict[str, np.ndarray]
"""Those arrays as built (`nominal_dynamics`): every episode's draws start from them."""


def nominal_dynamics(model: mujoco.MjModel) -> NominalDynamics:
    """Copies of `model`'s `RANDOMISED_MODEL_FIELDS`, as compiled."""
    return {name: getattr(model, name).copy() for name in RANDOMISED_MODEL_FIELDS}


@dataclass(frozen=True)
class RobotIndices:
    """Where the randomised robot lives in the model: trunk body, leg bodies, its actuators,
    joints and their dofs, and whether Kd is joint damping (`A1.limit_position_error`)."""

    trunk: int
    links: np.ndarray
    actuators: np.ndarray
    joints: np.ndarray
    dofs: np.ndarray
    damped: bool


def apply_dynamics(model: mujoco.MjModel, data: mujoco.MjData, nominal: NominalDynamics,
                   robot: RobotIndices, draws: dict[str, float | list[float]]) -> None:
    """Sets `model` to `nominal` changed by `draws`, then `mj_setConst` with `data` kept."""
    for name, value in nominal.items():
        getattr(model, name)[:] = value
    if "friction_scale" in draws:
        model.geom_friction[:, 0] *= draws["friction_scale"]
    trunk = robot.trunk
    if "trunk_added_mass_kg" in draws:
        mass = nominal["body_mass"][trunk]
        new_mass = max(mass + draws["trunk_added_mass_kg"], MIN_TRUNK_MASS_KG)
        model.body_mass[trunk] = new_mass
        model.body_inertia[trunk] *= new_mass / mass
    if "trunk_com_offset_m" in draws:
        model.body_ipos[trunk] += draws["trunk_com_offset_m"]
    if "link_mass_scale" in draws:
        model.body_mass[robot.links] *= draws["link_mass_scale"]
        model.body_inertia[robot.links] *= draws["link_mass_scale"]
    acts = robot.actuators
    strength = draws.get("motor_strength_scale", 1.0)
    kp = strength * draws.get("kp_scale", 1.0)
    kd = strength * draws.get("kd_scale", 1.0)
    model.actuator_gainprm[acts, 0] *= kp  # position actuator: Kp (q* - q) - Kd qdot
    model.actuator_biasprm[acts, 1] *= kp
    model.actuator_biasprm[acts, 2] *= kd
    model.dof_damping[robot.dofs] *= kd
    if robot.damped:  # the actuator's range is Kp times the error bound; the joint's the motor's
        model.actuator_forcerange[acts] *= kp
        model.jnt_actfrcrange[robot.joints] *= strength
    else:
        model.actuator_forcerange[acts] *= strength
    if "joint_friction_loss_nm" in draws:
        model.dof_frictionloss[robot.dofs] = draws["joint_friction_loss_nm"]
    if "armature_scale" in draws:
        model.dof_armature[robot.dofs] *= draws["armature_scale"]
    if draws.keys() & {"trunk_added_mass_kg", "link_mass_scale", "armature_scale",
                       "trunk_com_offset_m"}:
        state = (data.qpos.copy(), data.qvel.copy(), data.act.copy(), data.ctrl.copy())
        mujoco.mj_setConst(model, data)  # inverse weights of the soft constraints
        data.qpos[:], data.qvel[:], data.act[:], data.ctrl[:] = state
