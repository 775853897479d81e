"""`LocomotionStep`: the per-step MDP of `Locomotion` over N worlds, written once.

The composer task holds one with N = 1, `LocomotionBatch` one for its sub-envs. Actions,
state read, rewards, termination, commands, CPG reference and observations run as numpy over
N; command sources, cube triggers and curriculum reports stay with each world's task.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
from dm_control import mjcf

from loco_suite.arenas.terrain_heights import BatchTerrainHeights
from loco_suite.tasks import observations as keys
from loco_suite.tasks.actions import NUM_JOINTS, ActionPipeline
from loco_suite.tasks.actuator import torque_limits
from loco_suite.tasks.base import MIN_UPRIGHT_Z, LocoTask
from loco_suite.tasks.commands import VALID_GAITS, Command, command_vector, steering_displacement
from loco_suite.tasks.cpg import get_gait
from loco_suite.tasks.observation_buffers import ObservationBuffers
from loco_suite.tasks.orientation import HEADING, TILT, UPRIGHT, YAW, body_frame
from loco_suite.tasks.reference import CommandAt, ReferenceBuffer
from loco_suite.tasks.reward_terms import RewardInputs, reward_terms
from loco_suite.tasks.rewards import clearance_points
from loco_suite.tasks.worlds import StateRows, World
from loco_suite.walkers.batch_scan import HeightmapCasts


@dataclasses.dataclass
class BatchStep:
    """One control step of every world; arrays have a leading axis of n worlds.
    `observation`'s arrays are the step's own buffers, valid until the next step or reset."""

    observation: dict[str, np.ndarray]
    reward: np.ndarray
    discount: np.ndarray
    last: np.ndarray
    reward_terms: dict[str, np.ndarray]
    ground_fraction: np.ndarray
    speed_mps: np.ndarray
    num_sanitised_actions: np.ndarray
    diverged: np.ndarray
    episode_level: np.ndarray | None


class LocomotionStep:
    """The MDP step of `tasks` (one `Locomotion` per world, configs alike) on `physics`."""

    def __init__(self, tasks: Sequence[LocoTask], physics: Sequence[mjcf.Physics]) -> None:
        self._worlds = [World(task, p) for task, p in zip(tasks, physics, strict=True)]
        if any(world.layout() != self._worlds[0].layout() for world in self._worlds):
            raise ValueError("worlds differ in their models' layout; a batch needs them alike")
        self._rows = StateRows(self._worlds)
        config = self.config = tasks[0].config
        n = self.num_envs = len(tasks)
        self._dt_s = config.timing.control_timestep_s
        self.time_limit_s = np.full(n, config.timing.time_limit_s)
        """Each world's episodes end once its physics time reaches this (s)."""
        joint_range = self._worlds[0].model.jnt_range[self._worlds[0].joint_ids]
        self._joint_range_rad = (joint_range[:, 0].copy(), joint_range[:, 1].copy())
        self.pipeline = ActionPipeline(config.actions, joint_range_rad=self._joint_range_rad)
        self.pipeline.reset(np.zeros((n, NUM_JOINTS)))
        self.reference = ReferenceBuffer(n, config.lookaheads, config.cpg)
        self._horizon = max(config.lookaheads)
        self._clearance = config.reward.w_clearance > 0.0
        self._terrain_heights = BatchTerrainHeights([world.arena for world in self._worlds])
        self._throws = config.thrown_objects is not None
        # Each world's next cube triggers (base x m, time s) and its time at the step's start.
        self._throw_x, self._throw_t = np.full(n, np.inf), np.full(n, np.inf)
        self._time_s = np.zeros(n)
        walkers = [world.walker for world in self._worlds]
        self._heightmaps = HeightmapCasts(
            [w.scanner for w in walkers], [w.rear_scanner for w in walkers]
            if config.rear_heightmap else None, [w.model for w in self._worlds],
            [w.data for w in self._worlds], None if config.perception else config.blind_heightmap_m)
        self._observations = ObservationBuffers(
            n, config.effective_noise, walkers[0].scanner.config,
            walkers[0].rear_scanner.config if config.rear_heightmap else None,
            len(config.lookaheads), config.randomization)
        self.observations = self._observations.buffers
        """The current observation of every world (the step's buffers, not copies)."""
        self._base_pos, self._quat = np.zeros((n, 3)), np.zeros((n, 4))
        self._q = np.zeros((n, NUM_JOINTS))
        self._sources = [task.command_source for task in tasks]
        # Sources asked every step; a held one's command is read once per episode.
        self._asked = np.array([i for i, source in enumerate(self._sources)
                                if not getattr(source, "held", False)], int)
        self.commands: list[Command] = [Command()] * n
        """Each world's command in force now."""
        self._command = self.observations[keys.COMMAND]  # the observation's vectors
        self._speed, self._lateral = self._command[:, 1], self._command[:, 2]  # views
        # The command at the horizon's end, for the reference step.
        self._ahead_frequency_hz = np.zeros(n)
        self._ahead_duty = np.zeros(n)
        self._ahead_offsets_rad = np.zeros((n, 4))
        self.target_world = np.zeros((n, 2))
        """Each world's target displacement (m) over this control step, world frame."""
        self.ground_fraction = np.zeros((n, 4))
        """Fraction of the last step's substeps each foot touched the ground."""
        self.num_sanitised = np.zeros(n, np.int64)
        """Non-finite action entries of each world's episode so far."""
        self.diverged = np.zeros(n, bool)
        """Whether each world's physics diverged at its last step."""
        self.reward_terms: dict[str, np.ndarray] = {}
        """The last step's weighted reward terms, (n,) each."""
        self._levels = np.zeros(n) if hasattr(tasks[0], "episode_level") else None
        self._gait_offsets = {g: np.array(get_gait(g).phase_offsets_rad) for g in VALID_GAITS}
        # The worlds whose task follows the base (`note_base_position`: terrain progress).
        self._tracking = [i for i, task in enumerate(tasks)
                          if type(task).note_base_position is not LocoTask.note_base_position]
        self._pending = np.zeros(n, bool)  # worlds reset whose first observation is not read
        randomization = config.randomization
        self._latency = randomization is not None and (
            randomization.observation_latency_steps is not None
            or randomization.action_latency_steps is not None)
        self._action_delay = np.zeros(n, np.intp)  # physics steps, per world
        self._observation_delay = np.zeros(n, np.intp)
        self._targets = np.zeros((n, NUM_JOINTS))  # the joint targets a late action applies
        self._late_qpos = np.zeros((n, self._worlds[0].state_qpos.size))
        self._late_qvel = np.zeros((n, self._worlds[0].state_qvel.size))
        self._late_touch = np.zeros((n, 4))
        self._motor_strength = np.ones(n)  # scales the actuator model's envelope
        self._last: BatchStep | None = None

    @property
    def noise_rngs(self) -> list[np.random.Generator]:
        """Each world's observation-noise stream (its task re-seeds it at every episode)."""
        return self._observations.noise_rngs

    @property
    def last_step(self) -> BatchStep:
        """What the last `after_physics` returned."""
        if self._last is None:
            raise RuntimeError("no control step has run yet")
        return self._last

    def begin_episode(self, index: int, command: Command, target_world: np.ndarray,
                      initial_phase_rad: float, command_at: CommandAt,
                      joint_angles: np.ndarray) -> None:
        """World `index` starts an episode: command, CPG reference and action filter at rest at
        `joint_angles`; the rest is read by `observe_reset`."""
        self.target_world[index] = target_world
        self._set_commands([index], [command])
        self.reference.reset(index, initial_phase_rad, command_at)
        self._set_ahead([index], [command])
        self.pipeline.reset_row(index, joint_angles)
        self.ground_fraction[index] = 0.0
        self.num_sanitised[index] = 0
        self.diverged[index] = False
        self._pending[index] = True

    def set_randomization(self, index: int, draws: dict) -> None:
        """What of world `index`'s episode draws (`randomization.draw_dynamics`) acts in the
        step: sensor errors, latencies (physics steps) and the motors' strength."""
        self._observations.set_errors(index, draws)
        self._observation_delay[index] = draws.get("observation_latency_steps", 0)
        self._action_delay[index] = draws.get("action_latency_steps", 0)
        self._motor_strength[index] = draws.get("motor_strength_scale", 1.0)

    def observe_reset(self, index: int) -> None:
        """World `index`'s first observation, once its reset state is forwarded (called by
        its observables' first read); a no-op when it is read already."""
        if not self._pending[index]:
            return
        self._pending[index] = False
        world = self._worlds[index]
        task = world.task
        self._read_positions(self._rows.qpos.read(), index)
        self._time_s[index] = world.data.time
        self._throw_x[index], self._throw_t[index] = task.next_throw_trigger()
        if self._clearance:
            self._terrain_heights.load(index)
        if self._levels is not None:
            self._levels[index] = task.episode_level
        self._heightmaps.reset(index)
        frame = body_frame(self._quat)
        only = np.zeros(self.num_envs, bool)
        only[index] = True
        self._observations.update(
            frame=frame, joint_angles=self._q, base_velocity=self._rows.qvel.read(),
            touch=self._rows.touch.read(), **self._heightmaps(self._base_pos, frame[:, YAW], only),
            reference_contacts=self.reference.reference_contacts(),
            target_world=self.target_world, diverged=self.diverged, time_s=self._time_s,
            reset=index)

    def _read_positions(self, qpos: np.ndarray,
                        rows: int | slice | np.ndarray = slice(None)) -> None:
        """Base position, quaternion and joint angles of `rows` from their qpos rows."""
        self._base_pos[rows] = qpos[rows, :3]
        self._quat[rows] = qpos[rows, 3:7]
        self._q[rows] = qpos[rows, 7:]

    def apply_actions(self, actions: np.ndarray, ended: np.ndarray | None = None) -> None:
        """Joint targets from `actions` (n, 12) rad written to every world's controls, and
        the cubes due thrown (none for `ended` worlds, see `after_physics`)."""
        n = self.num_envs
        actions = np.asarray(actions, np.float64)
        if actions.size != n * NUM_JOINTS:
            raise ValueError(f"actions must have shape ({n}, {NUM_JOINTS}), got {actions.shape}")
        actions = actions.reshape(n, NUM_JOINTS)
        self._read_positions(self._rows.qpos.read())  # as the physics is now (moved or not)
        self._xy_before = self._base_pos[:, :2].copy()
        if self.config.actuator is not None:
            self._set_torque_limits(self._rows.qvel.read()[:, 6:])
        targets = self.pipeline(actions, self._q)
        if self.pipeline.last_num_sanitised:  # the rows' non-finite entries, counted
            self.num_sanitised += np.count_nonzero(~np.isfinite(actions), axis=1)
        if self._latency:
            self._targets[:] = targets  # written during each world's physics (`physics`)
        else:
            self._rows.ctrl.write(targets)
        if self._throws:
            self._throw_due(ended)

    def _set_torque_limits(self, joint_velocity_radps: np.ndarray) -> None:
        """Each motor's torque range this control step, from its joint's velocity now
        (`actuator.torque_limits`): the actuator's range, or the joint's where Kd is joint
        damping (the actuator's then bounds the position error)."""
        low, high = torque_limits(joint_velocity_radps, self.config.actuator)
        low, high = low * self._motor_strength[:, None], high * self._motor_strength[:, None]
        for world, lo, hi in zip(self._worlds, low, high, strict=True):
            limits = (world.model.jnt_actfrcrange if world.damped
                      else world.model.actuator_forcerange)
            index = world.joint_ids if world.damped else world.actuators
            limits[index, 0], limits[index, 1] = lo, hi

    def physics(self, index: int) -> bool:
        """World `index`'s physics of one control step (False: it diverged), with its latencies:
        the action applied and the observed state read that many physics steps in."""
        world = self._worlds[index]
        if not self._latency:
            return world.runner.advance()
        data = world.data

        def apply() -> None:
            data.ctrl[world.actuators] = self._targets[index]

        def read() -> None:
            self._late_qpos[index] = data.qpos[world.state_qpos]
            self._late_qvel[index] = data.qvel[world.state_qvel]
            self._late_touch[index] = data.sensordata[world.touch]

        n_substeps = world.runner.n_substeps
        pauses = [(int(self._action_delay[index]), apply)]
        if self._observation_delay[index] > 0:
            pauses.append((n_substeps - int(self._observation_delay[index]), read))
        return world.runner.advance(sorted(pauses, key=lambda pause: pause[0]))

    def _throw_due(self, ended: np.ndarray | None) -> None:
        """`Locomotion.throw_if_due` for the worlds whose base x or time reaches their next
        trigger (the others would not launch), before their physics; none for `ended`."""
        reached = (self._base_pos[:, 0] >= self._throw_x) | (self._time_s >= self._throw_t)
        if ended is not None:
            reached &= ~ended
        for i in np.flatnonzero(reached):
            world = self._worlds[i]
            world.task.throw_if_due(world.physics, self._base_pos[i])
            self._throw_x[i], self._throw_t[i] = world.task.next_throw_trigger()

    def after_physics(self, diverged: np.ndarray, ended: np.ndarray | None = None
                      ) -> BatchStep:
        """Everything after the worlds' physics: rewards, termination, commands, reference,
        observations. `ended` worlds (next-step autoreset) are discarded and not reported."""
        n = self.num_envs
        rows = self._rows
        self.diverged[:] = diverged
        time_s = np.array([world.data.time for world in self._worlds])
        qpos, qvel, torque, touch = (rows.qpos.read(), rows.qvel.read(), rows.torque.read(),
                                     rows.touch.read())
        touch_force = rows.touch_force.read().reshape(n, -1, 4)
        if rows.damper is not None:
            torque += rows.damper.read()
        feet = rows.feet.read().reshape(n, 4, 3) if self._clearance else None
        ok = slice(None)  # the rows whose state is read: all, unless some diverged
        any_diverged = bool(np.logical_or.reduce(diverged))  # (ndarray.any: a Python wrapper)
        if any_diverged:  # MuJoCo reset their data: read as zeros, kept out of the state
            ok = ~diverged
            time_s[diverged] = 0.0
            for values in (qvel, torque, touch, touch_force, feet):
                if values is not None:
                    values[diverged] = 0.0
        self._time_s[:] = time_s
        self._read_positions(qpos, ok)
        for i in self._tracking:
            if ended is None or not ended[i]:
                self._worlds[i].task.note_base_position(self._base_pos[i])
        qdot = qvel[:, 6:]
        self.ground_fraction[ok] = (np.add.reduce(touch_force[ok] > 0.0, axis=1, dtype=np.float64)
                                    / touch_force.shape[1])  # counts, as floats
        frame = body_frame(self._quat)
        up_xy, heading_xy = frame[:, TILT], frame[:, HEADING]

        reward_config = self.config.reward
        foot_z = terrain_z = None
        if self._clearance:
            feet[..., 2] -= self._worlds[0].foot_radius_m
            points = clearance_points(feet[..., :2], heading_xy, reward_config)
            foot_z, terrain_z = feet[..., 2], self._terrain_heights(points)
        terms = reward_terms(RewardInputs(
            displacement_xy=self._base_pos[:, :2] - self._xy_before,
            target_xy=self.target_world, up_xy=up_xy, ground_fraction=self.ground_fraction,
            ref_contacts=self.reference.reference_contacts()[:, 0], torque=torque,
            joint_vel=qdot, heading_xy=heading_xy, foot_z=foot_z, terrain_z=terrain_z,
            joint_pos=self._q, joint_range_rad=self._joint_range_rad),
            reward_config)
        reward = np.zeros(n)
        for value in terms.values():
            reward += value  # 0 + the terms in order, as `reward_terms.total`
        fell = frame[:, UPRIGHT] < MIN_UPRIGHT_Z
        terminal = fell | diverged
        last = terminal | (time_s >= self.time_limit_s)
        if any_diverged:
            reward[diverged] = 0.0
            for values in terms.values():
                values[diverged] = 0.0
        self.reward_terms = terms

        self._update_commands(time_s)
        joint_angles, seen_frame, base_velocity = self._q, frame, qvel
        if self._latency and self._observation_delay.any():  # observed as it was, k steps ago
            late = (self._observation_delay > 0) & ~diverged
            seen_qpos, base_velocity, touch = qpos.copy(), qvel.copy(), touch.copy()
            seen_qpos[late], base_velocity[late] = self._late_qpos[late], self._late_qvel[late]
            touch[late] = self._late_touch[late]
            seen_frame, joint_angles = body_frame(seen_qpos[:, 3:7]), seen_qpos[:, 7:]
        self._observations.update(
            frame=seen_frame, joint_angles=joint_angles, base_velocity=base_velocity,
            touch=touch, **self._heightmaps(self._base_pos, seen_frame[:, YAW], ~diverged),
            reference_contacts=self.reference.reference_contacts(),
            target_world=self.target_world, diverged=diverged, time_s=time_s)
        self._last = BatchStep(
            observation=self.observations, reward=reward,
            discount=np.where(terminal, 0.0, 1.0), last=last | diverged, reward_terms=terms,
            ground_fraction=self.ground_fraction, speed_mps=self._speed.copy(),
            num_sanitised_actions=self.num_sanitised.copy(), diverged=diverged.copy(),
            episode_level=None if self._levels is None else self._levels.copy())
        return self._last

    def _update_commands(self, time_s: np.ndarray) -> None:
        """Each world's command now and at the horizon's end (its source asked, unless it is
        held), the targets, then one reference step for all."""
        asked = self._asked
        if asked.size:
            self._set_commands(asked, [self._sources[i](time_s[i], self._base_pos[i, :2])
                                       for i in asked])
        self.target_world[:] = steering_displacement(
            self._base_pos[:, :2], self._speed, self._lateral, self._dt_s,
            self.config.steering_time_constant_s)
        if asked.size:
            # The look-ahead's new last state uses the command horizon - 1 steps from now.
            steps_ahead = self._horizon - 1
            ahead_time = time_s[asked] + steps_ahead * self._dt_s
            ahead_xy = self._base_pos[asked, :2] + steps_ahead * self.target_world[asked]
            self._set_ahead(asked, [self._sources[i](t, xy) for i, t, xy
                                    in zip(asked, ahead_time, ahead_xy, strict=True)])
        self.reference.step(self._ahead_frequency_hz, self._ahead_duty, self._ahead_offsets_rad)

    def _set_commands(self, rows: Sequence[int], commands: Sequence[Command]) -> None:
        """The current commands of worlds `rows`, and the observation's command vectors."""
        for i, c in zip(rows, commands, strict=True):
            self.commands[i] = c
        self._command[rows] = [command_vector(c) for c in commands]

    def _set_ahead(self, rows: Sequence[int], commands: Sequence[Command]) -> None:
        """The commands of worlds `rows` at the horizon's end."""
        self._ahead_frequency_hz[rows] = [c.frequency_hz for c in commands]
        self._ahead_duty[rows] = [c.duty_factor for c in commands]
        self._ahead_offsets_rad[rows] = [self._gait_offsets[c.gait] for c in commands]
