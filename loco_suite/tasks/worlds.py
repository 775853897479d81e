"""The worlds of a `LocomotionStep`: each one's task, MuJoCo handles and state indices, and the
rows of all their MjData arrays that a step reads and writes, one call per array."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from dm_control import mjcf

from loco_suite.simulation.data_rows import DataRows
from loco_suite.tasks.base import LocoTask


class World:
    """One world's task, raw MuJoCo handles and index arrays."""

    def __init__(self, task: LocoTask, physics: mjcf.Physics) -> None:
        walker = task.walker
        addr = walker.addresses(physics)
        if addr.free_qpos is None:
            raise ValueError("the walker must be attached by a free joint")
        self.task, self.physics = task, physics
        self.model, self.data = physics.model.ptr, physics.data.ptr
        self.runner = task.substep_runner
        self.walker, self.arena = walker, task.arena
        self.qpos, self.dof, self.actuators = addr.qpos, addr.dof, addr.actuators
        self.touch, self.feet, self.foot_radius_m = addr.touch, addr.feet, addr.foot_radius_m
        self.free_qpos, self.free_dof = addr.free_qpos, addr.free_dof
        self.damped = walker.damped_joints
        self.joint_ids = np.asarray(physics.bind(walker.joints).element_id)
        # What the step reads of qpos and qvel: (base position, quaternion, joint angles),
        # (linear, angular, joint velocities).
        self.state_qpos = np.concatenate([np.arange(self.free_qpos, self.free_qpos + 7),
                                          self.qpos])
        self.state_qvel = np.concatenate([np.arange(self.free_dof, self.free_dof + 6),
                                          self.dof])

    def layout(self) -> tuple:
        """What the step reads by the first world's indices: equal across its worlds."""
        data = self.data
        return (data.qpos.size, data.qvel.size, data.actuator_force.size, data.sensordata.size,
                self.free_qpos, self.free_dof, self.damped, self.qpos.tobytes(),
                self.dof.tobytes(), self.actuators.tobytes(), self.touch.tobytes(),
                self.feet.tobytes(), self.foot_radius_m.tobytes(), self.runner.n_substeps)


class StateRows:
    """What the step reads from every world's MjData after its physics, one call per array
    (`DataRows`), and writes before it (the controls)."""

    def __init__(self, worlds: Sequence[World]) -> None:
        first, datas = worlds[0], [world.data for world in worlds]
        self.ctrl = DataRows([data.ctrl for data in datas], first.actuators)
        self.qpos = DataRows([data.qpos for data in datas], first.state_qpos)
        self.qvel = DataRows([data.qvel for data in datas], first.state_qvel)
        self.torque = DataRows([data.actuator_force for data in datas], first.actuators)
        self.damper = (DataRows([data.qfrc_damper for data in datas], first.dof)
                       if first.damped else None)
        self.touch = DataRows([data.sensordata for data in datas], first.touch)
        self.touch_force = DataRows([data.history for data in datas],
                                    [world.runner.history_indices.ravel() for world in worlds])
        self.feet = DataRows([data.geom_xpos for data in datas],
                             (3 * first.feet[:, None] + np.arange(3)).ravel())
