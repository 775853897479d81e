"""Sim-in-the-loop: the simulated A1 driven only through `Controller`'s interface, with latency.

Every 25 ms the sensors become a `Reading` (a perfect state estimator, the arena's exact
elevation map) and the controller's targets are applied, with observation and action
latencies in physics steps as the task's randomised latency.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from dm_control import composer

from loco_suite.deploy.controller import Controller, Reading
from loco_suite.tasks.base import MIN_UPRIGHT_Z
from loco_suite.tasks.commands import Command
from loco_suite.tasks.observation_layout import FOOT_CONTACT_FORCE_N
from loco_suite.tasks.orientation import quaternion_to_roll_pitch_yaw, upright_z
from loco_suite.walkers.a1 import StateAddresses

HEIGHTMAP_SOURCES = ("elevation", "rays")
"""A reading's heightmap source: the arena's elevation map (ray-marched) or MuJoCo's ray cast."""


@dataclass(frozen=True)
class SimTrace:
    """One run, per control step: time (s), the reading's base position (m), yaw (rad),
    world velocity (m/s) and feet in contact (+1 / -1), the CPG's reference at t (+1 / -1),
    the joint targets returned (rad); and whether it fell."""

    time_s: np.ndarray
    base_position_m: np.ndarray
    yaw_rad: np.ndarray
    base_velocity_mps: np.ndarray
    foot_contacts: np.ndarray
    reference_contacts: np.ndarray
    joint_targets_rad: np.ndarray
    fell: bool


class SimLoop:
    """A loco_suite A1 env's physics driven through `controller` alone."""

    def __init__(self, env: composer.Environment, controller: Controller,
                 observation_latency_steps: int = 0, action_latency_steps: int = 0,
                 heightmap: str = "elevation") -> None:
        if heightmap not in HEIGHTMAP_SOURCES:
            raise ValueError(f"heightmap must be one of {HEIGHTMAP_SOURCES}, got {heightmap!r}")
        self._env, self._controller, self._heightmap = env, controller, heightmap
        self._runner = env.task.substep_runner
        n = self._runner.n_substeps
        for name, steps in (("observation_latency_steps", observation_latency_steps),
                            ("action_latency_steps", action_latency_steps)):
            if not 0 <= steps < n:
                raise ValueError(f"{name} must be in [0, {n}) physics steps, got {steps}")
        self._observation_latency = observation_latency_steps
        self._action_latency = action_latency_steps
        self._addresses = StateAddresses(env.task.walker, env.physics)

    def reading(self) -> Reading:
        """The robot's sensors now, as the controller takes them."""
        physics, walker = self._env.physics, self._env.task.walker
        data, addr = physics.data.ptr, self._addresses
        base = data.qpos[addr.free_qpos:addr.free_qpos + 3].copy()
        quat = data.qpos[addr.free_qpos + 3:addr.free_qpos + 7].copy()
        if self._heightmap == "elevation":
            front, rear = self._controller.heightmaps(self._elevation, base, quat)
        else:
            yaw = quaternion_to_roll_pitch_yaw(quat)[2]
            model, data_ptr = physics.model.ptr, data
            front = walker.scanner.scan(model, data_ptr, base, yaw)
            rear = (walker.rear_scanner.scan(model, data_ptr, base, yaw)
                    if self._controller.rear_fan else None)
        return Reading(
            joint_angles_rad=data.qpos[addr.qpos], orientation_quat=quat,
            angular_velocity_radps=data.qvel[addr.free_dof + 3:addr.free_dof + 6],
            base_position_m=base, base_velocity_mps=data.qvel[addr.free_dof:addr.free_dof + 3],
            foot_forces_n=data.sensordata[addr.touch], heightmap_m=front, rear_heightmap_m=rear)

    def _elevation(self, points: np.ndarray) -> np.ndarray:
        return self._env.task.arena.terrain_height(points[..., 0], points[..., 1])

    def run(self, command: Command, steps: int) -> SimTrace:
        """Resets the env (its course, pose and CPG phase), then `steps` control steps under
        `command`, or until the trunk tips over."""
        self._env.reset()
        task, physics = self._env.task, self._env.physics
        self._controller.reset(task.episode_initial_phase_rad)
        data = physics.data.ptr
        actuators = self._addresses.actuators
        targets = np.zeros(actuators.size)
        rows: list[tuple] = []
        reading = self.reading()
        fell = False

        def apply() -> None:
            data.ctrl[actuators] = targets

        def read() -> None:
            nonlocal reading
            reading = self.reading()

        pauses = [(self._action_latency, apply)]
        if self._observation_latency:
            pauses.append((self._runner.n_substeps - self._observation_latency, read))
        pauses.sort(key=lambda pause: pause[0])
        for _ in range(steps):
            targets[:] = self._controller.step(reading, command)
            yaw = quaternion_to_roll_pitch_yaw(reading.orientation_quat)[2]
            rows.append((data.time, reading.base_position_m, yaw, reading.base_velocity_mps,
                         np.where(reading.foot_forces_n > FOOT_CONTACT_FORCE_N, 1.0, -1.0),
                         self._controller.reference_contacts[0], targets.copy()))
            if not self._runner.advance(pauses):
                raise self._runner.divergence()
            if not self._observation_latency:
                reading = self.reading()
            quat = data.qpos[self._addresses.free_qpos + 3:self._addresses.free_qpos + 7]
            if upright_z(quat) < MIN_UPRIGHT_Z:
                fell = True
                break
        columns = [np.array(column) for column in zip(*rows, strict=True)]
        return SimTrace(*columns, fell=fell)
