"""The paper's CPG-guided perceptive locomotion task (Sec. III), on any loco_suite arena."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf
from dm_control.composer.observation import observable
from dm_control.rl import control

from loco_suite.arenas.base import LocoArena
from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks import observations as obs_keys
from loco_suite.tasks.actions import ActionConfig, ActionPipeline
from loco_suite.tasks.base import LocoTask, TimingConfig
from loco_suite.tasks.commands import (
    STEERING_TIME_CONSTANT_S,
    VALID_GAITS,
    Command,
    CommandSource,
    ConstantCommand,
    SampledCommand,
    target_displacement_world,
    to_yaw_frame,
)
from loco_suite.tasks.cpg import DEFAULT_LOOKAHEADS, CPGConfig
from loco_suite.tasks.observations import NoiseConfig, gaussian_corruptor
from loco_suite.tasks.orientation import heading_components, tilt_components
from loco_suite.tasks.perturbations import (
    ThrownCube,
    ThrownObjectConfig,
    ThrowSchedule,
    obstacle_triggers_x,
)
from loco_suite.tasks.reference import ReferenceBuffer
from loco_suite.tasks.rewards import (
    RewardConfig,
    RewardInputs,
    clearance_points,
    reward_terms,
)
from loco_suite.walkers.a1 import A1
from loco_suite.walkers.heightmap import rear_ray_grid


@dataclass(frozen=True)
class LocomotionConfig:
    """Everything the task does, with the paper's values as defaults.

    command: a `Command` (held constant), a `CommandSource` (e.g. `ScheduledCommand`), or
    None for the paper's training distribution, sampled per episode from
    `frequency_range_hz` x `speed_range_mps` with `gait` and `duty_factor`.
    perception=False blinds the heightmap (paper ablation): every cell then reads
    `blind_heightmap_m`, what flat ground reads at the nominal height, so shapes are kept.
    initial_yaw_range_rad: each episode starts at a yaw drawn from U(-range, range) (0, the
    paper: facing the target), so a policy must learn to turn onto its course.
    steering_time_constant_s: how fast the target steers back to the line y = 0 (s;
    `target_displacement_world`). The authors' code asks for the whole lateral offset in one
    control step (pass `timing.control_timestep_s` for it), a bang-bang steering that swings
    the trunk through +-25 deg; the default 0.5 s is a documented deviation.
    rear_heightmap: also observe the rear feet's terrain (True or "hips": `REAR_RAY_GRID`, 64
    rays; "body": `BODY_RAY_GRID`, 112 rays on to the front heightmap's near edge; with the
    heightmap's noise; not in the paper, whose rear feet step blind: its Sec. VI future
    work). Off by default.
    """

    command: Command | CommandSource | None = None
    frequency_range_hz: tuple[float, float] = (1.5, 2.5)
    speed_range_mps: tuple[float, float] = (0.4, 0.8)
    gait: str = "trot"
    duty_factor: float = 0.5
    lookaheads: tuple[int, ...] = DEFAULT_LOOKAHEADS
    perception: bool = True
    blind_heightmap_m: float = 0.27
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    noise_scale: float | None = None
    """Shortcut overriding `noise.noise_scale` (e.g. `load(..., noise_scale=10)`)."""
    thrown_objects: ThrownObjectConfig | None = None
    reward: RewardConfig = field(default_factory=RewardConfig)
    actions: ActionConfig = field(default_factory=ActionConfig)
    cpg: CPGConfig = field(default_factory=CPGConfig)
    timing: TimingConfig = field(default_factory=TimingConfig)
    initial_yaw_range_rad: float = 0.0
    rear_heightmap: bool | str = False
    steering_time_constant_s: float = STEERING_TIME_CONSTANT_S

    def __post_init__(self) -> None:
        if not 0.0 <= self.initial_yaw_range_rad <= np.pi:
            raise ValueError(f"initial_yaw_range_rad must be in [0, pi], "
                             f"got {self.initial_yaw_range_rad}")
        if not (np.isfinite(self.steering_time_constant_s)
                and self.steering_time_constant_s > 0.0):
            raise ValueError(f"steering_time_constant_s must be finite and > 0, "
                             f"got {self.steering_time_constant_s}")
        if self.gait not in VALID_GAITS:
            raise ValueError(f"unknown gait {self.gait!r}; valid gaits: {VALID_GAITS}")
        if self.noise_scale is not None and not (np.isfinite(self.noise_scale)
                                                 and self.noise_scale >= 0):
            raise ValueError(f"noise_scale must be finite and >= 0, got {self.noise_scale}")
        rear_ray_grid(self.rear_heightmap)  # raises for a name that is not a grid's
        if abs(self.cpg.control_dt_s - self.timing.control_timestep_s) > 1e-12:
            raise ValueError("cpg.control_dt_s must equal timing.control_timestep_s")
        if abs(self.reward.control_dt_s - self.timing.control_timestep_s) > 1e-12:
            raise ValueError("reward.control_dt_s must equal timing.control_timestep_s")

    @property
    def effective_noise(self) -> NoiseConfig:
        if self.noise_scale is None:
            return self.noise
        return NoiseConfig(**{**vars(self.noise), "noise_scale": self.noise_scale})

    def command_source(self) -> CommandSource:
        if self.command is None:
            return SampledCommand(
                frequency_range_hz=self.frequency_range_hz, speed_range_mps=self.speed_range_mps,
                duty_factor_range=(self.duty_factor, self.duty_factor), gait=self.gait,
            )
        if isinstance(self.command, Command):
            return ConstantCommand(self.command)
        return self.command


class Locomotion(LocoTask):
    """Follow a commanded gait frequency and speed by imitating CPG reference contacts."""

    def __init__(self, walker: A1, arena: LocoArena,
                 config: LocomotionConfig = LocomotionConfig()) -> None:
        super().__init__(walker, arena, timing=config.timing)
        self._config = config
        self._commands = config.command_source()
        self._reference = ReferenceBuffer(1, config.lookaheads, config.cpg)
        self._pipeline = ActionPipeline(config.actions)
        actions = config.actions
        if actions.enable_rate_limit and actions.rate_limit_mode == "physics_step":
            walker.limit_position_error(actions.rate_limit_rad)
        self._cube = self._throws = None
        if config.thrown_objects is not None:
            self._cube = ThrownCube(config.thrown_objects)
            arena.add_free_entity(self._cube)
            self._throws = ThrowSchedule(config.thrown_objects)
        self._rng = np.random.default_rng()
        self._noise_rng = np.random.default_rng()
        self._command = Command()
        self._target_world = np.zeros(2)
        self._xy_before = np.zeros(2)
        self.reward_terms: dict[str, float] = {}
        self.num_sanitised_actions = 0
        self.diverged = False
        self._configure_observables(walker, config)

    # --- configuration --------------------------------------------------------------------

    def _configure_observables(self, walker: A1, config: LocomotionConfig) -> None:
        noise = config.effective_noise
        scale = noise.noise_scale

        def rng() -> np.random.Generator:
            return self._noise_rng

        walker_obs = walker.observables
        walker_obs.base_linear_velocity.enabled = True
        walker_obs.foot_contacts.enabled = True
        walker_obs.joints_pos.enabled = True
        # History and noise std per key from the policy observation's table.
        walker_obs.joints_pos.buffer_size = layout.field(obs_keys.JOINT_ANGLES).history
        walker_obs.joints_pos.corruptor = gaussian_corruptor(
            layout.noise_std(obs_keys.JOINT_ANGLES, noise), rng)
        walker_obs.joints_vel.corruptor = gaussian_corruptor(
            scale * noise.joint_velocity_radps, rng)
        walker_obs.heightmap.enabled = True
        walker.blind_heightmap_m = None if config.perception else config.blind_heightmap_m
        walker_obs.heightmap.corruptor = gaussian_corruptor(
            layout.noise_std(obs_keys.HEIGHTMAP, noise), rng)
        if config.rear_heightmap:
            walker.use_rear_ray_grid(rear_ray_grid(config.rear_heightmap))
            walker_obs.rear_heightmap.enabled = True
            walker_obs.rear_heightmap.corruptor = gaussian_corruptor(
                layout.noise_std(obs_keys.REAR_HEIGHTMAP, noise), rng)
        self._task_observables = {
            obs_keys.IMU: observable.Generic(
                self._imu, buffer_size=layout.field(obs_keys.IMU).history,
                corruptor=gaussian_corruptor(layout.noise_std(obs_keys.IMU, noise), rng)),
            obs_keys.REFERENCE_CONTACTS: observable.Generic(
                lambda physics: self._reference.reference_contacts()[0]),
            obs_keys.TARGET_DISPLACEMENT: observable.Generic(self._target_local),
            obs_keys.COMMAND: observable.Generic(lambda physics: self._command_vector()),
        }
        for item in self._task_observables.values():
            item.enabled = True

    @property
    def task_observables(self) -> dict[str, observable.Observable]:
        return self._task_observables

    @property
    def config(self) -> LocomotionConfig:
        return self._config

    @property
    def command(self) -> Command:
        """The command in force at the current control step."""
        return self._command

    @property
    def command_source(self) -> CommandSource:
        return self._commands

    @property
    def target_world(self) -> np.ndarray:
        """This step's target displacement (m), world frame."""
        return self._target_world.copy()

    @property
    def action_pipeline(self) -> ActionPipeline:
        return self._pipeline

    @property
    def reference(self) -> ReferenceBuffer:
        """The CPG reference (one env's)."""
        return self._reference

    @property
    def noise_rng(self) -> np.random.Generator:
        """The episode's observation-noise stream (re-drawn at every reset)."""
        return self._noise_rng

    def action_spec(self, physics: mjcf.Physics):
        return self.joint_target_spec(self._config.actions.clip_rad)

    # --- observation pieces ---------------------------------------------------------------

    def _imu(self, physics: mjcf.Physics) -> np.ndarray:
        """Roll, pitch (rad), roll rate, pitch rate, yaw rate (rad/s, body frame)."""
        rpy = self._walker.base_roll_pitch_yaw(physics)
        return np.concatenate([rpy[:2], self._walker.base_angular_velocity(physics)])

    def _target_local(self, physics: mjcf.Physics) -> np.ndarray:
        """This step's target displacement (set by `_update_command`) in the yaw frame."""
        return to_yaw_frame(self._target_world, self._walker.base_roll_pitch_yaw(physics)[2])

    def _command_vector(self) -> np.ndarray:
        """(frequency_hz, speed_mps, lateral_target_m, duty_factor, gait index)."""
        c = self._command
        return np.array([c.frequency_hz, c.speed_mps, c.lateral_target_m, c.duty_factor,
                         VALID_GAITS.index(c.gait)], dtype=np.float64)

    # --- commands and reference -----------------------------------------------------------

    def _time_s(self, physics: mjcf.Physics) -> float:
        return float(physics.data.ptr.time)

    def _command_at(self, physics: mjcf.Physics, steps_ahead: int) -> tuple[float, float, str]:
        """Command expected `steps_ahead` control steps from now, the base moving as told."""
        dt = self._config.timing.control_timestep_s
        xy = self._walker.base_position(physics)[:2] + steps_ahead * self._target_world
        c = self._commands(self._time_s(physics) + steps_ahead * dt, xy)
        return c.frequency_hz, c.duty_factor, c.gait

    def initial_yaw_rad(self, random_state: np.random.RandomState) -> float:
        yaw_range = self._config.initial_yaw_range_rad
        # No draw at range 0, so the paper's task keeps its random stream.
        return float(random_state.uniform(-yaw_range, yaw_range)) if yaw_range else 0.0

    def _update_command(self, physics: mjcf.Physics) -> None:
        xy = self._walker.base_position(physics)[:2]
        self._command = self._commands(self._time_s(physics), xy)
        self._target_world = target_displacement_world(
            xy, self._command, self._config.timing.control_timestep_s,
            self._config.steering_time_constant_s)

    # --- episode --------------------------------------------------------------------------

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState):
        super().initialize_episode(physics, random_state)
        task_seed, noise_seed = np.random.SeedSequence(random_state.randint(2**31)).spawn(2)
        self._rng = np.random.default_rng(task_seed)
        self._noise_rng = np.random.default_rng(noise_seed)
        self._commands.reset(self._rng)
        self._update_command(physics)
        phase0 = float(self._rng.uniform(-np.pi, np.pi))
        self._reference.reset(0, phase0, lambda k: self._command_at(physics, k))
        self._pipeline.reset(self._walker.joint_angles(physics))
        if self._cube is not None:
            self._cube.park(physics)
            self._throws.reset(self._episode_throw_triggers(physics))
        self.reward_terms = {}
        self.num_sanitised_actions = 0
        self.diverged = False

    def _episode_throw_triggers(self, physics: mjcf.Physics) -> tuple[float, ...]:
        """Cube triggers before this episode's obstacles (`before_obstacles_m`), if asked."""
        config = self._config.thrown_objects
        window, terrains = config.before_obstacles_m, config.before_obstacles_on
        if window is None or (terrains is not None
                              and self._arena.current_terrain not in terrains):
            return ()  # no draw, so the random stream stays as without the option
        return obstacle_triggers_x(self._arena.obstacle_intervals_x(),
                                   float(self._walker.base_position(physics)[0]), window,
                                   self._rng)

    def before_step(self, physics: mjcf.Physics, action, random_state) -> None:
        q = self._walker.joint_angles(physics)
        self._walker.set_joint_targets(physics, self._pipeline(action, q))
        self.num_sanitised_actions += self._pipeline.last_num_sanitised
        base = self._walker.base_position(physics)
        self._xy_before = base[:2]
        self.throw_if_due(physics, base)

    def throw_if_due(self, physics: mjcf.Physics, base_pos: np.ndarray) -> None:
        """Launch the cube if a trigger was passed (base x, m) or reached (time, s)."""
        if self._throws is not None and self._throws.due(base_pos[0], self._time_s(physics)):
            self._cube.launch(physics, base_pos, side=1.0 if self._rng.random() < 0.5 else -1.0)

    def next_throw_trigger(self) -> tuple[float, float]:
        """(base x m, time s) at which `throw_if_due` launches next (inf, inf without throws
        or with none left): a batch asks only the sub-envs that reach one."""
        return (math.inf, math.inf) if self._throws is None else self._throws.next_trigger()

    def step_physics(self, physics: mjcf.Physics) -> None:
        try:
            super().step_physics(physics)
        except control.PhysicsError:
            self.diverged = True
            raise

    def after_step(self, physics: mjcf.Physics, random_state) -> None:
        if self.diverged:  # the environment ends the episode; the state may be non-finite
            return
        base = self._walker.base_position(physics)
        xy = base[:2]
        reference_now = self._reference.reference_contacts()[0, 0]
        quat = self._walker.base_quaternion(physics)
        heading_xy = heading_components(quat)
        foot_z, terrain_z = self._clearance_inputs(physics, heading_xy) or (None, None)
        self.reward_terms = reward_terms(RewardInputs(
            displacement_xy=xy - self._xy_before,
            target_xy=self._target_world,
            up_xy=tilt_components(quat),
            ground_fraction=self.ground_fraction,
            ref_contacts=reference_now,
            torque=self._walker.joint_torques(physics),
            joint_vel=self._walker.joint_velocities(physics),
            heading_xy=heading_xy,
            foot_z=foot_z,
            terrain_z=terrain_z,
        ), self._config.reward)
        self._update_command(physics)
        # The reference's new last state advances with the command of the step before it,
        # horizon - 1 steps from the new time.
        self._reference.step_env(0, *self._command_at(physics, self._reference.horizon - 1))
        self.note_base_position(base)

    def note_base_position(self, base_pos: np.ndarray) -> None:
        """Told the base position (m) after every control step; terrain tasks track progress."""

    def _clearance_inputs(self, physics: mjcf.Physics, heading_xy: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray] | None:
        """(foot_z, terrain_z) of the clearance reward, from the arena's exact terrain height;
        None when the term is off (no terrain lookups then)."""
        config = self._config.reward
        if config.w_clearance <= 0.0:
            return None
        feet = self._walker.foot_bottoms(physics)
        points = clearance_points(feet[:, :2], heading_xy, config)
        return feet[:, 2], self._arena.terrain_height(points[..., 0], points[..., 1])

    def get_reward(self, physics: mjcf.Physics) -> float:
        return float(sum(self.reward_terms.values()))

    def should_terminate_episode(self, physics: mjcf.Physics) -> bool:
        return self.fell(physics) or self.diverged

    def get_discount(self, physics: mjcf.Physics) -> float:
        return 0.0 if self.should_terminate_episode(physics) else 1.0

