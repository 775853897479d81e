"""Common composer task plumbing: timing, reset pose, physics stepping, termination."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dm_control import composer, mjcf
from dm_env import specs

from loco_suite.arenas.base import LocoArena
from loco_suite.simulation.physics_stepping import SubstepRunner
from loco_suite.tasks.orientation import upright_z
from loco_suite.walkers.a1 import A1, RESET_HEIGHT_M, STAND_POSE_RAD


@dataclass(frozen=True)
class TimingConfig:
    """Paper timing: 1 ms physics, 25 substeps per control step (40 Hz), 1000-step episodes."""

    physics_timestep_s: float = 0.001
    control_timestep_s: float = 0.025
    episode_steps: int = 1000

    @property
    def n_substeps(self) -> int:
        return int(round(self.control_timestep_s / self.physics_timestep_s))

    @property
    def time_limit_s(self) -> float:
        return self.episode_steps * self.control_timestep_s

    def __post_init__(self) -> None:
        ratio = self.control_timestep_s / self.physics_timestep_s
        if self.physics_timestep_s <= 0 or abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise ValueError(
                "control_timestep_s must be a positive integer multiple of physics_timestep_s, "
                f"got {self.control_timestep_s} and {self.physics_timestep_s}")
        if self.episode_steps < 1:
            raise ValueError(f"episode_steps must be >= 1, got {self.episode_steps}")


MIN_UPRIGHT_Z = 0.5
"""Termination: the trunk's up-vector z below this (tilt beyond 60 degrees), paper code."""


class LocoTask(composer.Task):
    """An A1 on a loco_suite arena; actions are applied once per control step."""

    def __init__(self, walker: A1, arena: LocoArena, timing: TimingConfig = TimingConfig(),
                 reset_height_m: float = RESET_HEIGHT_M) -> None:
        self._walker = walker
        self._arena = arena
        self._timing = timing
        self._reset_height_m = reset_height_m
        arena.add_free_entity(walker)
        for sensor in walker.foot_touch_sensors:  # keep every substep's reading (history)
            sensor.nsample = timing.n_substeps
        self.set_timesteps(control_timestep=timing.control_timestep_s,
                           physics_timestep=timing.physics_timestep_s)
        self._runner: SubstepRunner | None = None

    @property
    def root_entity(self) -> LocoArena:
        return self._arena

    @property
    def walker(self) -> A1:
        return self._walker

    @property
    def arena(self) -> LocoArena:
        return self._arena

    @property
    def timing(self) -> TimingConfig:
        return self._timing

    @property
    def substep_runner(self) -> SubstepRunner:
        """Steps this task's physics a control step at a time (set when the model compiles)."""
        if self._runner is None:
            raise RuntimeError("the physics is not compiled yet: reset the environment first")
        return self._runner

    def after_compile(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        touch_ids = physics.bind(self._walker.foot_touch_sensors).element_id
        self._runner = SubstepRunner(physics.model.ptr, physics.data.ptr,
                                     self._timing.n_substeps, touch_ids)

    def initial_base_xy(self, random_state: np.random.RandomState) -> np.ndarray:
        """Where an episode starts (world x, y); terrain tasks override this."""
        return np.zeros(2)

    def initial_yaw_rad(self, random_state: np.random.RandomState) -> float:
        """The trunk's yaw at the start of an episode (rad); 0 faces world +x."""
        return 0.0

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState):
        self._arena.prepare_episode(random_state)
        xy = self.initial_base_xy(random_state)
        ground_z = float(self._arena.terrain_height(xy[0], xy[1]))
        half_yaw = 0.5 * self.initial_yaw_rad(random_state)
        self._walker.set_pose(physics, position=(xy[0], xy[1], ground_z + self._reset_height_m),
                              quaternion=(np.cos(half_yaw), 0.0, 0.0, np.sin(half_yaw)))
        self._walker.set_velocity(physics, velocity=np.zeros(3), angular_velocity=np.zeros(3))
        physics.bind(self._walker.joints).qpos = STAND_POSE_RAD
        physics.bind(self._walker.joints).qvel = 0.0
        physics.bind(self._walker.actuators).ctrl = STAND_POSE_RAD

    def note_base_position(self, base_pos: np.ndarray) -> None:
        """Told the base position (m) after every control step; terrain tasks track progress."""

    def step_physics(self, physics: mjcf.Physics) -> None:
        """One control step of physics in C; `control.PhysicsError` if it diverged."""
        if not self._runner.advance():
            raise self._runner.divergence()

    def upright_z(self, physics: mjcf.Physics) -> float:
        """z component of the trunk's up-vector in the world frame (1 when level)."""
        return float(upright_z(self._walker.base_quaternion(physics)))

    def fell(self, physics: mjcf.Physics) -> bool:
        return self.upright_z(physics) < MIN_UPRIGHT_Z

    def should_terminate_episode(self, physics: mjcf.Physics) -> bool:
        return self.fell(physics)

    def get_discount(self, physics: mjcf.Physics) -> float:
        return 0.0 if self.fell(physics) else 1.0

    def joint_target_spec(self, bound_rad: float) -> specs.BoundedArray:
        """Action spec of 12 joint-target offsets (rad) within +-bound_rad."""
        return specs.BoundedArray(shape=(12,), dtype=np.float64, minimum=np.full(12, -bound_rad),
                                  maximum=np.full(12, bound_rad), name="joint_target_offsets_rad")
