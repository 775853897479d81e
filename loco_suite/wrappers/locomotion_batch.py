"""`LocomotionBatch`: N `Locomotion` environments stepped together, the per-step maths batched.

composer steps one environment at a time, and the paper's task spends more Python per control
step (hooks, observables, action pipeline, CPG, rewards: ~400-600 us) than MuJoCo spends on its
25 substeps. Here each sub-env still makes its own `mj_step` call of all substeps; the
controls are written and the state read for all N at once (`simulation.data_rows`, one call
per MjData array), the heightmaps cast in C for all N (`walkers.batch_scan`), and the action
pipeline, the CPG reference, the commands' targets, the rewards, the observations and their
noise (`batch_observation`) run as numpy over all N. Resets go through each
sub-env's own composer `reset()` (terrain, curriculum, pose, command, CPG phase), after
which its state is loaded into the batch. The MDP is the composer task's:
`tests/test_locomotion_batch.py` steps both side by side (noise, thrown cubes, clearance
reward and curriculum included).
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Sequence

import numpy as np

from loco_suite.simulation.data_rows import DataRows
from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks import observations as keys
from loco_suite.tasks.actions import ActionPipeline
from loco_suite.tasks.base import MIN_UPRIGHT_Z
from loco_suite.tasks.commands import (
    VALID_GAITS,
    Command,
    steering_displacement,
)
from loco_suite.tasks.cpg import get_gait
from loco_suite.tasks.locomotion import Locomotion
from loco_suite.tasks.orientation import heading_components, tilt_components, upright_z
from loco_suite.tasks.reference import ReferenceBuffer
from loco_suite.tasks.rewards import RewardInputs, clearance_points, reward_terms
from loco_suite.walkers.a1 import quaternions_to_roll_pitch_yaw
from loco_suite.wrappers.batch_observation import (
    OBSERVATION_KEYS,
    REAR_OBSERVATION_KEYS,
    BatchObservables,
)
from loco_suite.wrappers.batch_terrain import BatchTerrainHeights

NUM_JOINTS = 12


@dataclasses.dataclass
class BatchStep:
    """One control step of every sub-env; arrays have a leading axis of n sub-envs.

    `observation` holds composer's keys and per-env shapes; its arrays are the batch's own
    buffers, valid until the next `step` or `reset`.
    """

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


class _SubEnv:
    """One sub-env's raw MuJoCo handles and index arrays."""

    def __init__(self, env: LocoEnvironment) -> None:
        task: Locomotion = env.task
        physics = env.physics
        walker = task.walker
        addr = walker.addresses(physics)
        if addr.free_qpos is None:
            raise ValueError("LocomotionBatch needs the walker attached by a free joint")
        self.env, self.task, self.physics = env, task, physics
        self.model, self.data = physics.model.ptr, physics.data.ptr
        self.runner = task.substep_runner
        self.walker = walker
        self.arena = task.arena
        self.qpos, self.dof, self.actuators = addr.qpos, addr.dof, addr.actuators
        self.touch, self.feet, self.foot_radius_m = addr.touch, addr.feet, addr.foot_radius_m
        self.free_qpos, self.free_dof = addr.free_qpos, addr.free_dof
        self.damped = walker.damped_joints

    def layout(self) -> tuple:
        """What the batch reads by the first sub-env's indices: equal across its sub-envs."""
        data = self.data
        return (data.qpos.size, data.qvel.size, data.actuator_force.size, data.sensordata.size,
                self.free_qpos, self.free_dof, self.damped, self.qpos.tobytes(),
                self.dof.tobytes(), self.actuators.tobytes(), self.touch.tobytes(),
                self.feet.tobytes(), self.foot_radius_m.tobytes(), self.runner.n_substeps)


class _StateRows:
    """What the batch reads from every sub-env's MjData after its physics, one call per
    array (`DataRows`), and writes before it (the controls)."""

    def __init__(self, subs: Sequence[_SubEnv]) -> None:
        first, datas = subs[0], [sub.data for sub in subs]
        fq, fd = first.free_qpos, first.free_dof
        self.ctrl = DataRows([data.ctrl for data in datas], first.actuators)
        # (base position, quaternion, joint angles), (linear, angular, joint velocities).
        self.qpos = DataRows([data.qpos for data in datas],
                             np.concatenate([np.arange(fq, fq + 7), first.qpos]))
        self.qvel = DataRows([data.qvel for data in datas],
                             np.concatenate([np.arange(fd, fd + 6), first.dof]))
        self.torque = DataRows([data.actuator_force for data in datas], first.actuators)
        self.damper = (DataRows([data.qfrc_damper for data in datas], first.dof)
                       if first.damped else None)
        self.touch = DataRows([data.sensordata for data in datas], first.touch)
        self.touch_force = DataRows([data.history for data in datas],
                                    [sub.runner.history_indices.ravel() for sub in subs])
        self.feet = DataRows([data.geom_xpos for data in datas],
                             (3 * first.feet[:, None] + np.arange(3)).ravel())


def batch_incompatibility(env: object) -> str | None:
    """Why `env` cannot join a `LocomotionBatch` (None if it can)."""
    task = getattr(env, "task", None)
    if not isinstance(env, LocoEnvironment) or not isinstance(task, Locomotion):
        return (f"LocomotionBatch steps LocoEnvironments of a Locomotion task, got "
                f"{type(env).__name__} of {type(task).__name__}")
    observed = tuple(env.observation_spec())
    if observed not in (OBSERVATION_KEYS, REAR_OBSERVATION_KEYS):
        return (f"LocomotionBatch computes the observables {OBSERVATION_KEYS} (and "
                f"{keys.REAR_HEIGHTMAP}); this env has {observed} (step it alone instead)")
    return None


def _check_same(envs: Sequence[LocoEnvironment]) -> None:
    """Every sub-env must run the same batched maths: same configs, same observables."""
    for env in envs:
        reason = batch_incompatibility(env)
        if reason is not None:
            raise TypeError(reason)
    first = envs[0].task.config
    for env in envs:
        config = env.task.config
        for name in ("reward", "actions", "cpg", "timing", "lookaheads", "perception",
                     "blind_heightmap_m", "effective_noise", "rear_heightmap",
                     "steering_time_constant_s"):
            if getattr(config, name) != getattr(first, name):
                raise ValueError(f"sub-envs differ in LocomotionConfig.{name}; a batch needs "
                                 f"them equal")
        # Each task launches its own cube on its own triggers; the batch only asks whether.
        if (config.thrown_objects is None) != (first.thrown_objects is None):
            raise ValueError("sub-envs differ in whether objects are thrown "
                             "(LocomotionConfig.thrown_objects); a batch needs them alike")


class LocomotionBatch:
    """Steps `envs` (built alike, e.g. by one `loco_suite.load` call each) in lock-step.

    `reset(i)` starts a new episode of sub-env i through composer; `step(actions)` advances
    all. A sub-env belongs to the batch once loaded: stepping it alone afterwards would use
    its task's stale per-step state (reward terms, filter, reference).
    """

    def __init__(self, envs: Sequence[LocoEnvironment]) -> None:
        if not envs:
            raise ValueError("LocomotionBatch needs at least one env")
        envs = list(envs)
        _check_same(envs)
        first = [env.reset().observation for env in envs]
        self._subs = [_SubEnv(env) for env in envs]
        layout = self._subs[0].layout()
        if any(sub.layout() != layout for sub in self._subs):
            raise ValueError("sub-envs differ in their models' layout; a batch needs them alike")
        self._rows = _StateRows(self._subs)
        config = envs[0].task.config
        self._config = config
        n = self.num_envs = len(envs)
        self._dt_s = config.timing.control_timestep_s
        self._time_limit_s = np.array([env.time_limit_s for env in envs])
        self._pipeline = ActionPipeline(config.actions)
        self._pipeline.reset(np.zeros((n, NUM_JOINTS)))
        self._reference = ReferenceBuffer(n, config.lookaheads, config.cpg)
        self._horizon = max(config.lookaheads)
        self._clearance = config.reward.w_clearance > 0.0
        self._terrain_heights = BatchTerrainHeights([sub.arena for sub in self._subs])
        self._throws = config.thrown_objects is not None
        # Each sub-env's next cube triggers (base x m, time s) and its time at the step's start.
        self._throw_x = np.full(n, np.inf)
        self._throw_t = np.full(n, np.inf)
        self._time_s = np.zeros(n)
        self._observables = BatchObservables(
            envs[0].observation_spec(), config, [sub.walker for sub in self._subs],
            [sub.model for sub in self._subs], [sub.data for sub in self._subs])
        self._obs = self._observables.buffers
        self._base_pos = np.zeros((n, 3))
        self._quat = np.zeros((n, 4))
        self._q = np.zeros((n, NUM_JOINTS))
        self._sources = [sub.task.command_source for sub in self._subs]
        # Sources asked every step; a held one's command is read once per episode (`_load`).
        self._asked = np.array([i for i, source in enumerate(self._sources)
                                if not getattr(source, "held", False)], int)
        self._command = np.zeros((n, 5))  # now: the observation's (frequency, speed, ...)
        self._speed, self._lateral = self._command[:, 1], self._command[:, 2]  # views
        # The command at the horizon's end, for the reference step.
        self._ahead_frequency_hz = np.zeros(n)
        self._ahead_duty = np.zeros(n)
        self._ahead_offsets_rad = np.zeros((n, 4))
        self._target_world = np.zeros((n, 2))
        self._ground = np.zeros((n, 4))
        self._num_sanitised = np.zeros(n, np.int64)
        self._levels = (np.zeros(n) if hasattr(self._subs[0].task, "episode_level") else None)
        self._gait_offsets = {g: np.array(get_gait(g).phase_offsets_rad) for g in VALID_GAITS}
        for index, observation in enumerate(first):
            self._load(index, observation)

    @property
    def envs(self) -> list[LocoEnvironment]:
        return [sub.env for sub in self._subs]

    @property
    def observation(self) -> dict[str, np.ndarray]:
        """The current observation of every sub-env (the batch's buffers, not copies)."""
        return self._obs

    @property
    def ground_fraction(self) -> np.ndarray:
        """(n, 4) fraction of the last step's substeps each foot touched the ground."""
        return self._ground

    def reset(self, index: int) -> None:
        """A new episode for sub-env `index`, drawn by its composer environment."""
        self._load(index, self._subs[index].env.reset().observation)

    def _load(self, index: int, observation: dict[str, np.ndarray]) -> None:
        """Copy sub-env `index`'s freshly reset task state and first observation into the
        batch's rows."""
        sub = self._subs[index]
        if sub.env.physics.data.ptr is not sub.data:
            raise RuntimeError(f"sub-env {index} compiled a new physics at its reset; a batch "
                               f"keeps each sub-env's MjData (recompile_mjcf_every_episode "
                               f"must stay False)")
        task = sub.task
        self._observables.load(index, observation, task.noise_rng)
        self._pipeline.set_row(index, task.action_pipeline.state)
        self._reference.load(index, task.reference)
        self._read_state(index, sub)
        self._target_world[index] = task.target_world
        self._set_commands([index], [task.command])
        self._set_ahead([index], [task.command])
        self._ground[index] = task.ground_fraction
        self._num_sanitised[index] = 0
        self._time_s[index] = sub.data.time
        self._throw_x[index], self._throw_t[index] = task.next_throw_trigger()
        if self._clearance:
            self._terrain_heights.load(index)
        if self._levels is not None:
            self._levels[index] = task.episode_level

    def _read_state(self, index: int, sub: _SubEnv) -> None:
        """Base position, quaternion and joint angles of sub-env `index` after a reset."""
        qpos = sub.data.qpos
        self._base_pos[index] = qpos[sub.free_qpos: sub.free_qpos + 3]
        self._quat[index] = qpos[sub.free_qpos + 3: sub.free_qpos + 7]
        self._q[index] = qpos[sub.qpos]

    def step(self, actions: np.ndarray, ended: np.ndarray | None = None) -> BatchStep:
        """Applies `actions` (n, 12) rad and advances every sub-env one control step.

        Finished sub-envs (`last`) are not reset here: call `reset(i)` for each. `ended`
        (n,) bool marks sub-envs whose episode ended at an earlier step and that are reset
        after this one (next-step autoreset): they step with the others, their results are
        to be discarded, and their task hears neither their position (its curriculum reports
        the episode's last) nor a cube trigger.
        """
        n = self.num_envs
        actions = np.asarray(actions, np.float64)
        if actions.size != n * NUM_JOINTS:
            raise ValueError(f"actions must have shape ({n}, {NUM_JOINTS}), got {actions.shape}")
        actions = actions.reshape(n, NUM_JOINTS)
        self._num_sanitised += np.count_nonzero(~np.isfinite(actions), axis=1)
        targets = self._pipeline(actions, self._q)
        xy_before = self._base_pos[:, :2].copy()
        diverged = np.zeros(n, bool)
        time_s = np.zeros(n)
        rows = self._rows
        if self._throws:
            self._throw_due(ended)
        rows.ctrl.write(targets)
        for i, sub in enumerate(self._subs):
            if sub.runner.advance():
                time_s[i] = sub.data.time
            else:  # as composer: end the episode, warn
                logging.warning(sub.runner.divergence())
                sub.task.diverged = diverged[i] = True
        self._time_s[:] = time_s
        qpos, qvel, torque, touch = (rows.qpos.read(), rows.qvel.read(), rows.torque.read(),
                                     rows.touch.read())
        touch_force = rows.touch_force.read().reshape(n, -1, 4)
        if rows.damper is not None:
            torque += rows.damper.read()
        feet = rows.feet.read().reshape(n, 4, 3) if self._clearance else np.zeros((n, 4, 3))
        ok = slice(None)  # the rows whose state is read: all, unless some diverged
        if diverged.any():  # MuJoCo reset their data: read as zeros, kept out of the state
            ok = ~diverged
            for values in (qvel, torque, touch, touch_force, feet):
                values[diverged] = 0.0
        self._base_pos[ok] = qpos[ok, :3]
        self._quat[ok] = qpos[ok, 3:7]
        self._q[ok] = qpos[ok, 7:]
        for i, (sub, base_pos) in enumerate(zip(self._subs, self._base_pos, strict=True)):
            if ended is None or not ended[i]:
                sub.task.note_base_position(base_pos)
        lin_vel, ang_vel, qdot = qvel[:, :3], qvel[:, 3:6], qvel[:, 6:]
        feet[..., 2] -= self._subs[0].foot_radius_m
        self._ground[ok] = (touch_force[ok] > 0.0).mean(axis=1)
        roll_pitch_yaw = quaternions_to_roll_pitch_yaw(self._quat)
        up_xy, heading_xy = tilt_components(self._quat), heading_components(self._quat)

        reward_config = self._config.reward
        foot_z = terrain_z = None
        if self._clearance:
            points = clearance_points(feet[..., :2], heading_xy, reward_config)
            foot_z, terrain_z = feet[..., 2], self._terrain_heights(points)
        terms = reward_terms(RewardInputs(
            displacement_xy=self._base_pos[:, :2] - xy_before, target_xy=self._target_world,
            up_xy=up_xy, ground_fraction=self._ground,
            ref_contacts=self._reference.reference_contacts()[:, 0], torque=torque,
            joint_vel=qdot, heading_xy=heading_xy, foot_z=foot_z, terrain_z=terrain_z),
            reward_config)
        reward = sum(terms.values(), np.zeros(n))
        fell = upright_z(self._quat) < MIN_UPRIGHT_Z
        terminal = fell | diverged
        last = terminal | (time_s >= self._time_limit_s)
        reward[diverged] = 0.0
        for values in terms.values():
            values[diverged] = 0.0

        self._update_commands(time_s)
        self._observables.update(
            base_pos=self._base_pos, roll_pitch_yaw=roll_pitch_yaw, joint_angles=self._q,
            lin_vel=lin_vel, ang_vel=ang_vel, touch=touch,
            reference_contacts=self._reference.reference_contacts(),
            target_world=self._target_world, diverged=diverged)
        return BatchStep(
            observation=self._obs, reward=reward, discount=np.where(terminal, 0.0, 1.0),
            last=last | diverged, reward_terms=terms, ground_fraction=self._ground,
            speed_mps=self._speed.copy(), num_sanitised_actions=self._num_sanitised.copy(),
            diverged=diverged, episode_level=None if self._levels is None else self._levels.copy())

    def _throw_due(self, ended: np.ndarray | None) -> None:
        """`Locomotion.throw_if_due` for the sub-envs whose base x or time reaches their next
        trigger (the others would not launch), before their physics; none for `ended`."""
        reached = (self._base_pos[:, 0] >= self._throw_x) | (self._time_s >= self._throw_t)
        if ended is not None:
            reached &= ~ended
        for i in np.flatnonzero(reached):
            sub = self._subs[i]
            sub.task.throw_if_due(sub.physics, self._base_pos[i])
            self._throw_x[i], self._throw_t[i] = sub.task.next_throw_trigger()

    def _update_commands(self, time_s: np.ndarray) -> None:
        """Each env's command now and at the horizon's end (`Locomotion._update_command` and
        `_command_at`; sources not held are asked), then one reference step for all."""
        asked = self._asked
        if asked.size:
            self._set_commands(asked, [self._sources[i](time_s[i], self._base_pos[i, :2])
                                       for i in asked])
        self._target_world[:] = steering_displacement(
            self._base_pos[:, :2], self._speed, self._lateral, self._dt_s,
            self._config.steering_time_constant_s)
        if asked.size:
            # The new last state of the look-ahead advances with the command of the step
            # before it, horizon - 1 steps from now (as `Locomotion.after_step`).
            steps_ahead = self._horizon - 1
            ahead_time = time_s[asked] + steps_ahead * self._dt_s
            ahead_xy = self._base_pos[asked, :2] + steps_ahead * self._target_world[asked]
            self._set_ahead(asked, [self._sources[i](t, xy) for i, t, xy
                                    in zip(asked, ahead_time, ahead_xy, strict=True)])
        self._reference.step(self._ahead_frequency_hz, self._ahead_duty, self._ahead_offsets_rad)
        self._obs[keys.COMMAND][:] = self._command

    def _set_commands(self, rows: Sequence[int], commands: Sequence[Command]) -> None:
        """The current commands of sub-envs `rows`, as the observation's command vector."""
        self._command[rows] = [(c.frequency_hz, c.speed_mps, c.lateral_target_m, c.duty_factor,
                                VALID_GAITS.index(c.gait)) for c in commands]

    def _set_ahead(self, rows: Sequence[int], commands: Sequence[Command]) -> None:
        """The commands of sub-envs `rows` at the horizon's end."""
        self._ahead_frequency_hz[rows] = [c.frequency_hz for c in commands]
        self._ahead_duty[rows] = [c.duty_factor for c in commands]
        self._ahead_offsets_rad[rows] = [self._gait_offsets[c.gait] for c in commands]
