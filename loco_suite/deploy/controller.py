"""`Controller`: a trained policy's 40 Hz loop on a robot, without the simulator.

A `Reading` and a `Command` in, PD joint targets out, through the task's own reference,
observation and action code. Imports neither MuJoCo nor dm_control.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field, fields

import numpy as np

from loco_suite.tasks import observations as keys
from loco_suite.tasks.actions import NUM_JOINTS, NUM_LEGS, ActionConfig, ActionPipeline
from loco_suite.tasks.commands import (
    STEERING_TIME_CONSTANT_S,
    Command,
    command_vector,
    steering_displacement,
)
from loco_suite.tasks.cpg import DEFAULT_LOOKAHEADS, CPGConfig, get_gait
from loco_suite.tasks.observation_buffers import ObservationBuffers
from loco_suite.tasks.observation_layout import flat_size, flatten, policy_fields
from loco_suite.tasks.observations import NoiseConfig
from loco_suite.tasks.orientation import YAW, body_frame
from loco_suite.tasks.reference import ReferenceBuffer
from loco_suite.walkers.ray_grid import RayFan, RayGridConfig, rear_ray_grid

MANIFEST_FILE = "manifest.json"
"""What `agents.ship` writes beside a shipped policy's files."""
Policy = Callable[[np.ndarray], np.ndarray]
"""Flat observation (`Controller.input_size` floats) -> action (12,) rad."""
Elevation = Callable[[np.ndarray], np.ndarray]
"""An elevation map: world points (..., 2) m -> terrain heights (...) m (NaN: unknown)."""


def read_manifest(path: str) -> dict | None:
    """The manifest.json of a policy folder, or beside a policy file; None where there is none."""
    folder = path if os.path.isdir(path) else os.path.dirname(path)
    manifest_path = os.path.join(os.path.abspath(folder), MANIFEST_FILE)
    if not os.path.exists(manifest_path):
        return None
    with open(manifest_path) as f:
        return json.load(f)


def manifest_task_kwargs(manifest: dict) -> dict:
    """The task config overrides a shipped policy was trained with."""
    return dict((manifest.get("config") or {}).get("task_kwargs") or {})


def trained_steering_time_constant_s(manifest: dict) -> float | None:
    """The steering time constant (s) a manifest names: its own `steering_time_constant_s`
    (`agents.ship` records the one trained with), else its task config's; None if neither."""
    value = manifest.get("steering_time_constant_s")
    if value is None:
        value = manifest_task_kwargs(manifest).get("steering_time_constant_s")
    return None if value is None else float(value)


@dataclass(frozen=True)
class ControllerConfig:
    """What of the training task the controller must repeat (`from_task`, `from_manifest`).
    kp_nm_per_rad: (hip, thigh, calf) PD stiffness for the drivers; None: the paper's 100."""

    actions: ActionConfig = field(default_factory=ActionConfig)
    cpg: CPGConfig = field(default_factory=CPGConfig)
    lookaheads: tuple[int, ...] = DEFAULT_LOOKAHEADS
    control_timestep_s: float = 0.025
    steering_time_constant_s: float = STEERING_TIME_CONSTANT_S
    rear_heightmap: bool | str = False
    joint_range_rad: tuple[tuple[float, ...], tuple[float, ...]] | None = None
    kp_nm_per_rad: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        rear_ray_grid(self.rear_heightmap)  # names the valid choices
        if not (math.isfinite(self.control_timestep_s) and self.control_timestep_s > 0.0):
            raise ValueError(f"control_timestep_s must be > 0, got {self.control_timestep_s}")

    @classmethod
    def from_task(cls, config, joint_range_rad: tuple | None = None) -> ControllerConfig:
        """The controller of a task with `config` (a `LocomotionConfig`)."""
        return cls(actions=config.actions, cpg=config.cpg, lookaheads=tuple(config.lookaheads),
                   control_timestep_s=config.timing.control_timestep_s,
                   steering_time_constant_s=config.steering_time_constant_s,
                   rear_heightmap=config.rear_heightmap, joint_range_rad=joint_range_rad,
                   kp_nm_per_rad=(None if config.kp_nm_per_rad is None
                                  else tuple(config.kp_nm_per_rad)))

    @classmethod
    def from_manifest(cls, path: str) -> ControllerConfig:
        """The controller of a shipped policy: its manifest.json's task keywords and joint
        ranges (a folder or a file in it)."""
        manifest = read_manifest(path)
        if manifest is None:
            raise FileNotFoundError(f"no {MANIFEST_FILE} in or beside {path}")
        task = manifest_task_kwargs(manifest)
        read = {"actions": lambda v: ActionConfig(**v), "cpg": lambda v: CPGConfig(**v),
                "lookaheads": tuple, "rear_heightmap": lambda v: v}
        values: dict = {name: convert(task[name]) for name, convert in read.items() if name in task}
        if "control_timestep_s" in (task.get("timing") or {}):
            values["control_timestep_s"] = float(task["timing"]["control_timestep_s"])
        steering = trained_steering_time_constant_s(manifest)
        if steering is not None:
            values["steering_time_constant_s"] = steering
        if task.get("kp_nm_per_rad") is not None:
            values["kp_nm_per_rad"] = tuple(task["kp_nm_per_rad"])
        if manifest.get("joint_range_rad"):
            low, high = manifest["joint_range_rad"]
            values["joint_range_rad"] = (tuple(low), tuple(high))
        return cls(**values)


@dataclass(frozen=True)
class Reading:
    """One control step's inputs from the robot (SI units, state estimator's world frame).
    Legs FR, FL, RR, RL; joints hip, thigh, calf. Foot forces feed only the critic's flags."""

    joint_angles_rad: np.ndarray
    """(12,) measured joint angles."""
    orientation_quat: np.ndarray
    """(4,) the IMU's body-to-world unit quaternion (w, x, y, z)."""
    angular_velocity_radps: np.ndarray
    """(3,) the gyro's body-frame rates."""
    base_position_m: np.ndarray
    """(3,) estimated base position."""
    base_velocity_mps: np.ndarray
    """(3,) estimated base velocity, world frame."""
    foot_forces_n: np.ndarray
    """(4,) foot contact sensors' normal forces."""
    heightmap_m: np.ndarray
    """(192,) the front ray grid's readings (`Controller.heightmaps`)."""
    rear_heightmap_m: np.ndarray | None = None
    """The rear grid's readings, for a policy trained with one."""

    def __post_init__(self) -> None:
        shapes = {"joint_angles_rad": NUM_JOINTS, "orientation_quat": 4,
                  "angular_velocity_radps": 3, "base_position_m": 3, "base_velocity_mps": 3,
                  "foot_forces_n": NUM_LEGS}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            value = np.array(value, np.float64)  # a copy: the caller's buffers move on
            size = shapes.get(f.name, value.size)
            if value.shape != (size,) or not np.isfinite(value).all():
                raise ValueError(f"Reading.{f.name} must be {size} finite floats, got "
                                 f"{value.shape} {value if value.size <= 12 else ''}")
            object.__setattr__(self, f.name, value)


class Controller:
    """The policy's loop: `step(reading, command)` -> PD joint targets (12,) rad, at the
    rate the policy was trained at (40 Hz). `reset` before each run."""

    def __init__(self, policy: Policy, config: ControllerConfig = ControllerConfig()) -> None:
        self.config = config
        grid, rear_grid = RayGridConfig(), rear_ray_grid(config.rear_heightmap)
        self.fan = RayFan(grid)
        """The front ray grid (what `Reading.heightmap_m` reads)."""
        self.rear_fan = None if rear_grid is None else RayFan(rear_grid)
        self.fields = policy_fields(config.rear_heightmap)
        self.input_size = flat_size(self.fields)
        """Floats of the policy's input (268, or more with a rear heightmap)."""
        size = getattr(policy, "input_size", self.input_size)
        if size != self.input_size:
            raise ValueError(f"the policy takes {size} floats, this config's observation has "
                             f"{self.input_size} (rear_heightmap={config.rear_heightmap!r}; "
                             f"ControllerConfig.from_manifest reads the policy's own)")
        self._policy = policy
        self._observations = ObservationBuffers(1, NoiseConfig(noise_scale=0.0), grid,
                                                rear_grid, len(config.lookaheads))
        self.observation = self._observations.buffers
        """The observation the last step gave the policy (composer's keys, leading axis 1)."""
        self._reference = ReferenceBuffer(1, config.lookaheads, config.cpg)
        self._pipeline = ActionPipeline(config.actions, joint_range_rad=config.joint_range_rad)
        self._target = np.zeros((1, 2))
        self._time_s: float | None = None
        self._initial_phase_rad = 0.0

    def reset(self, initial_phase_rad: float = 0.0) -> None:
        """The next `step` starts a run: the filter at rest at its joint angles, leg FR's
        oscillator at `initial_phase_rad` and the others at the gait's offsets."""
        self._time_s = None
        self._initial_phase_rad = float(initial_phase_rad)

    @property
    def reference_contacts(self) -> np.ndarray:
        """The CPG's reference now and at the look-aheads, (len(lookaheads), 4), +1 stance."""
        return self._reference.reference_contacts()[0]

    def heightmaps(self, elevation: Elevation, base_position_m: np.ndarray,
                   orientation_quat: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """The ray grids' readings (front, rear or None) cast into an elevation map for a base
        at `base_position_m` with the IMU's `orientation_quat` (`RayFan.elevation_readings`)."""
        base = np.asarray(base_position_m, np.float64)
        yaw = float(body_frame(orientation_quat)[YAW])
        rear = (None if self.rear_fan is None
                else self.rear_fan.elevation_readings(elevation, base, yaw))
        return self.fan.elevation_readings(elevation, base, yaw), rear

    def step(self, reading: Reading, command: Command) -> np.ndarray:
        """One control step: the joint targets (12,) rad for the state in `reading` under the
        operator's `command`, which the reference assumes held over its look-ahead."""
        if not isinstance(command, Command):
            raise TypeError(f"command must be a loco_suite Command, got {type(command).__name__}")
        if (reading.rear_heightmap_m is None) != (self.rear_fan is None):
            raise ValueError("the policy observes a rear heightmap: give Reading.rear_heightmap_m"
                             if self.rear_fan is not None else
                             "the policy observes no rear heightmap: leave rear_heightmap_m None")
        for name, fan in (("heightmap_m", self.fan), ("rear_heightmap_m", self.rear_fan)):
            value = getattr(reading, name)
            if fan is not None and value.size != fan.config.num_rays:
                raise ValueError(f"Reading.{name} has {value.size} readings, the grid "
                                 f"{fan.config.num_rays}")
        q = reading.joint_angles_rad[None]
        self._observations.buffers[keys.COMMAND][0] = command_vector(command)
        self._target[:] = steering_displacement(
            reading.base_position_m[None, :2], np.array([command.speed_mps]),
            np.array([command.lateral_target_m]), self.config.control_timestep_s,
            self.config.steering_time_constant_s)
        starting = self._time_s is None
        if starting:
            self._time_s = 0.0
            ahead = (command.frequency_hz, command.duty_factor, command.gait)
            self._reference.reset(0, self._initial_phase_rad, lambda k: ahead)
            self._pipeline.reset(q)
        else:
            self._time_s += self.config.control_timestep_s
            self._reference.step(np.array([command.frequency_hz]),
                                 np.array([command.duty_factor]),
                                 np.array([get_gait(command.gait).phase_offsets_rad]))
        rear = reading.rear_heightmap_m
        self._observations.update(
            frame=body_frame(reading.orientation_quat[None]), joint_angles=q,
            base_velocity=np.concatenate([reading.base_velocity_mps,
                                          reading.angular_velocity_radps])[None],
            touch=reading.foot_forces_n[None],
            heights=reading.heightmap_m[None], rear_heights=None if rear is None else rear[None],
            reference_contacts=self._reference.reference_contacts(), target_world=self._target,
            diverged=np.zeros(1, bool), time_s=np.array([self._time_s]),
            reset=0 if starting else None)
        action = np.asarray(self._policy(self.policy_input()), np.float64)
        if action.shape != (NUM_JOINTS,):
            raise ValueError(f"the policy returned shape {action.shape}, not ({NUM_JOINTS},)")
        return self._pipeline(action[None], q)[0]

    def policy_input(self) -> np.ndarray:
        """The flat observation (`input_size`,) of the last step, as the policy saw it."""
        return flatten(self._observations.buffers, self.fields)[0]

