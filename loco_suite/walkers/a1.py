"""The Unitree A1 as a dm_control composer walker (MJCF from the maker's published data).

PD control is the paper's: position actuators, Kp = 100, Kd = (1, 2, 2), clipped at 33.5 N m,
evaluated by MuJoCo every physics step.
"""

from __future__ import annotations

import math
import os

import mujoco
import numpy as np
from dm_control import composer, mjcf
from dm_control.composer.observation import observable
from dm_control.locomotion.walkers import base

from loco_suite.tasks.cpg import LEG_NAMES
from loco_suite.tasks.observation_layout import FOOT_CONTACT_FORCE_N
from loco_suite.tasks.orientation import quaternion_to_roll_pitch_yaw
from loco_suite.walkers.heightmap import HeightmapScanner
from loco_suite.walkers.ray_grid import REAR_RAY_GRID, RayGridConfig

_XML_PATH = os.path.join(os.path.dirname(os.path.dirname(__file__)), "assets", "a1.xml")

JOINT_KINDS = ("hip", "thigh", "calf")
STAND_POSE_RAD = np.tile([0.0, 0.9, -1.8], 4)
"""Nominal stand (paper code's reset pose): trunk at about 0.27 m, feet on the ground."""
RESET_HEIGHT_M = 0.32
TORQUE_LIMIT_NM = 33.5


class A1(base.Walker):
    """Unitree A1 with the paper's 12 x 16 ray heightmap (and an optional rear one)."""

    def _build(self, name: str = "a1", ray_grid: RayGridConfig = RayGridConfig(),
               rear_ray_grid: RayGridConfig = REAR_RAY_GRID) -> None:
        self._mjcf_root = mjcf.from_path(_XML_PATH)
        if name:
            self._mjcf_root.model = name
        self._trunk = self._mjcf_root.find("body", "trunk")
        self._joints = tuple(self._mjcf_root.find("joint", f"{leg}_{kind}_joint")
                             for leg in LEG_NAMES for kind in JOINT_KINDS)
        self._actuators = tuple(self._mjcf_root.find_all("actuator"))
        self._foot_geoms = tuple(self._mjcf_root.find("geom", f"{leg}_foot") for leg in LEG_NAMES)
        self._foot_touch = tuple(
            self._mjcf_root.find("sensor", f"{leg}_foot_touch") for leg in LEG_NAMES)
        self._imu_site = self._mjcf_root.find("site", "imu")
        self.scanner = HeightmapScanner(ray_grid)
        self.rear_scanner = HeightmapScanner(rear_ray_grid)
        self._scan_time = None  # physics time of the readings in _scans
        self._scans: dict[HeightmapScanner, np.ndarray] = {}
        self._addr: StateAddresses | None = None
        self._rpy_quat: np.ndarray | None = None  # roll-pitch-yaw memo, keyed by quaternion
        self._rpy = np.zeros(3)
        self._damped_joints = False  # Kd as joint damping (see limit_position_error)

    def _build_observables(self) -> A1Observables:
        return A1Observables(self)

    @property
    def mjcf_model(self) -> mjcf.RootElement:
        return self._mjcf_root

    @property
    def root_body(self) -> mjcf.Element:
        return self._trunk

    @property
    def observable_joints(self) -> tuple[mjcf.Element, ...]:
        return self._joints

    @property
    def joints(self) -> tuple[mjcf.Element, ...]:
        """The 12 leg joints, order FR, FL, RR, RL x (hip, thigh, calf)."""
        return self._joints

    @property
    def actuators(self) -> tuple[mjcf.Element, ...]:
        return self._actuators

    @property
    def foot_geoms(self) -> tuple[mjcf.Element, ...]:
        return self._foot_geoms

    @property
    def foot_touch_sensors(self) -> tuple[mjcf.Element, ...]:
        return self._foot_touch

    def set_position_gains(self, kp_nm_per_rad: tuple[float, float, float]) -> None:
        """Kp (N m/rad) of the (hip, thigh, calf) position actuators of every leg, in place of
        the paper's 100 for all; Kd stays. Call before the model is compiled and before
        `limit_position_error`, whose force range is Kp times the error bound."""
        gains = tuple(float(kp) for kp in kp_nm_per_rad)
        if len(gains) != len(JOINT_KINDS) or not all(math.isfinite(k) and k > 0 for k in gains):
            raise ValueError(f"kp_nm_per_rad must be {len(JOINT_KINDS)} finite gains > 0 for "
                             f"{JOINT_KINDS}, got {kp_nm_per_rad!r}")
        for index, actuator in enumerate(self._actuators):
            actuator.kp = gains[index % len(JOINT_KINDS)]

    def limit_position_error(self, limit_rad: float) -> None:
        """Rate-limit the PD target at every physics step: |q* - q| <= limit_rad (paper code).

        Kp with force range +-Kp r, Kd as joint damping (not clipped at the motor limit).
        Call before the model is compiled.
        """
        if not (math.isfinite(limit_rad) and limit_rad > 0.0):
            raise ValueError(f"limit_rad must be finite and > 0, got {limit_rad}")
        for joint, actuator in zip(self._joints, self._actuators, strict=True):
            gains = actuator.dclass  # the joint kind's default class; its parent holds kp
            kp = actuator.kp if actuator.kp is not None else gains.parent.position.kp
            p_limit = min(kp * limit_rad, TORQUE_LIMIT_NM)
            joint.damping = gains.position.kv
            actuator.kv = 0.0
            actuator.forcerange = (-p_limit, p_limit)
            joint.actuatorfrcrange = (-TORQUE_LIMIT_NM, TORQUE_LIMIT_NM)
        self._damped_joints = True

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState):
        self._scan_time = None

    def after_step(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        self._scan_time = None

    @property
    def damped_joints(self) -> bool:
        """Whether Kd is joint damping (`limit_position_error`): torques then add qfrc_damper."""
        return self._damped_joints

    def addresses(self, physics: mjcf.Physics) -> StateAddresses:
        """Where this walker's joints, actuators, sensors and feet live in `physics`'s MjData:
        index arrays into its raw MjData (recomputed per compiled model)."""
        addr = self._addr
        if addr is not None and addr.physics is physics:  # the per-step fast path
            return addr
        if addr is None or addr.model is not physics.model.ptr:
            addr = self._addr = StateAddresses(self, physics)
        addr.physics = physics
        return addr

    # State read-outs: raw MjData, with no `mj_forward` and no binding overhead.

    def joint_angles(self, physics: mjcf.Physics) -> np.ndarray:
        """The 12 joint angles (rad), order FR, FL, RR, RL x (hip, thigh, calf)."""
        return physics.data.ptr.qpos[self.addresses(physics).qpos]

    def joint_velocities(self, physics: mjcf.Physics) -> np.ndarray:
        return physics.data.ptr.qvel[self.addresses(physics).dof]

    def joint_torques(self, physics: mjcf.Physics) -> np.ndarray:
        """Motor torques (N m) applied in the last physics step (PD: Kp and Kd terms)."""
        addr = self.addresses(physics)
        data = physics.data.ptr
        torque = data.actuator_force[addr.actuators]
        if self._damped_joints:
            return torque + data.qfrc_damper[addr.dof]
        return torque

    def set_joint_targets(self, physics: mjcf.Physics, q_target_rad: np.ndarray) -> None:
        """PD targets (rad) for the 12 position actuators."""
        physics.data.ptr.ctrl[self.addresses(physics).actuators] = q_target_rad

    def base_quaternion(self, physics: mjcf.Physics) -> np.ndarray:
        addr = self.addresses(physics)
        if addr.free_qpos is None:
            return physics.bind(self._trunk).xquat.copy()
        return physics.data.ptr.qpos[addr.free_qpos + 3: addr.free_qpos + 7].copy()

    def base_position(self, physics: mjcf.Physics) -> np.ndarray:
        addr = self.addresses(physics)
        if addr.free_qpos is None:
            return physics.bind(self._trunk).xpos.copy()
        return physics.data.ptr.qpos[addr.free_qpos: addr.free_qpos + 3].copy()

    def base_roll_pitch_yaw(self, physics: mjcf.Physics) -> np.ndarray:
        """Intrinsic z-y-x Euler angles (roll, pitch, yaw) of the trunk, rad."""
        quat = self.base_quaternion(physics)
        if self._rpy_quat is None or not np.array_equal(quat, self._rpy_quat):
            self._rpy_quat, self._rpy = quat, quaternion_to_roll_pitch_yaw(quat)
        return self._rpy.copy()

    def base_angular_velocity(self, physics: mjcf.Physics) -> np.ndarray:
        """Angular velocity of the trunk in its own frame (an IMU gyro), rad/s."""
        addr = self.addresses(physics)
        if addr.free_dof is None:
            return self._body_velocity(physics, local=True)[:3]
        return physics.data.ptr.qvel[addr.free_dof + 3: addr.free_dof + 6].copy()

    def base_linear_velocity_world(self, physics: mjcf.Physics) -> np.ndarray:
        addr = self.addresses(physics)
        if addr.free_dof is None:
            return self._body_velocity(physics, local=False)[3:]
        return physics.data.ptr.qvel[addr.free_dof: addr.free_dof + 3].copy()

    def _body_velocity(self, physics: mjcf.Physics, local: bool) -> np.ndarray:
        """6D velocity (angular, linear) of the trunk, in its frame or the world frame."""
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(physics.model.ptr, physics.data.ptr, mujoco.mjtObj.mjOBJ_BODY,
                                 physics.bind(self._trunk).element_id, vel, int(local))
        return vel

    def base_linear_velocity_yaw_frame(self, physics: mjcf.Physics) -> np.ndarray:
        """(vx, vy) in the yaw-aligned frame and vz in the world frame, m/s (paper code)."""
        vx, vy, vz = self.base_linear_velocity_world(physics)
        yaw = self.base_roll_pitch_yaw(physics)[2]
        cos_yaw, sin_yaw = math.cos(yaw), math.sin(yaw)
        return np.array([cos_yaw * vx + sin_yaw * vy, -sin_yaw * vx + cos_yaw * vy, vz])

    def foot_bottoms(self, physics: mjcf.Physics) -> np.ndarray:
        """World positions (4, 3) of the feet's lowest points (m), one substep old."""
        addr = self.addresses(physics)
        bottoms = physics.data.ptr.geom_xpos[addr.feet].copy()
        bottoms[:, 2] -= addr.foot_radius_m
        return bottoms

    def foot_contacts(self, physics: mjcf.Physics) -> np.ndarray:
        """Measured contacts (4,), +1 stance, -1 swing, from the foot touch sensors."""
        force = physics.data.ptr.sensordata[self.addresses(physics).touch]
        return np.where(force > FOOT_CONTACT_FORCE_N, 1.0, -1.0)

    def _scan_once(self, scanner: HeightmapScanner, physics: mjcf.Physics) -> np.ndarray:
        """`scanner`'s readings (m), cast at most once per control step (cached by time)."""
        time = physics.data.ptr.time
        if self._scan_time != time:
            self._scans.clear()
            self._scan_time = time
        scan = self._scans.get(scanner)
        if scan is None:
            yaw = self.base_roll_pitch_yaw(physics)[2]
            scan = self._scans[scanner] = scanner.scan(
                physics.model.ptr, physics.data.ptr, self.base_position(physics), yaw)
        return scan

    def heightmap(self, physics: mjcf.Physics) -> np.ndarray:
        """The 192 ray readings (m), cast at most once per control step."""
        return self._scan_once(self.scanner, physics)

    def use_rear_ray_grid(self, grid: RayGridConfig) -> None:
        """Cast `grid` for the rear heightmap (default `REAR_RAY_GRID`); before compiling."""
        self.rear_scanner = HeightmapScanner(grid)

    def rear_heightmap(self, physics: mjcf.Physics) -> np.ndarray:
        """The rear grid's readings (m; `REAR_RAY_GRID` unless `use_rear_ray_grid`), cast at
        most once per control step."""
        return self._scan_once(self.rear_scanner, physics)


class StateAddresses:
    """Where the walker's joints, actuators and sensors live in one compiled model."""

    def __init__(self, walker: A1, physics: mjcf.Physics) -> None:
        self.model = physics.model.ptr
        self.physics = physics
        self.qpos = np.asarray(physics.bind(walker.joints).qposadr, dtype=int)
        self.dof = np.asarray(physics.bind(walker.joints).dofadr, dtype=int)
        self.actuators = np.asarray(physics.bind(walker.actuators).element_id, dtype=int)
        self.touch = np.asarray(physics.bind(walker.foot_touch_sensors).adr, dtype=int)
        self.feet = np.asarray(physics.bind(walker.foot_geoms).element_id, dtype=int)
        self.foot_radius_m = physics.model.ptr.geom_size[self.feet, 0].copy()
        freejoint = mjcf.get_frame_freejoint(walker.mjcf_model)
        self.free_qpos = None if freejoint is None else int(physics.bind(freejoint).qposadr)
        self.free_dof = None if freejoint is None else int(physics.bind(freejoint).dofadr)


class A1Observables(base.WalkerObservables):
    """Proprioception, IMU, foot contacts and the heightmap of the A1."""

    _entity: A1

    @composer.observable
    def joints_pos(self):
        return observable.Generic(self._entity.joint_angles)

    @composer.observable
    def joints_vel(self):
        return observable.Generic(self._entity.joint_velocities)

    @composer.observable
    def base_roll_pitch(self):
        return observable.Generic(lambda physics: self._entity.base_roll_pitch_yaw(physics)[:2])

    @composer.observable
    def base_angular_velocity(self):
        return observable.Generic(self._entity.base_angular_velocity)

    @composer.observable
    def base_linear_velocity(self):
        return observable.Generic(self._entity.base_linear_velocity_yaw_frame)

    @composer.observable
    def foot_contacts(self):
        return observable.Generic(self._entity.foot_contacts)

    @composer.observable
    def heightmap(self):
        return observable.Generic(self._entity.heightmap)

    @composer.observable
    def rear_heightmap(self):
        return observable.Generic(self._entity.rear_heightmap)

    @property
    def proprioception(self):
        return [self.joints_pos, self.joints_vel, self.base_roll_pitch,
                self.base_angular_velocity, self.base_linear_velocity]

    @property
    def kinematic_sensors(self):
        return []

    @property
    def dynamic_sensors(self):
        return []
