"""The paper's CPG-guided perceptive locomotion task (Sec. III), on any loco_suite arena."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from dm_control import mjcf
from dm_control.composer.observation import observable

from loco_suite.arenas.base import LocoArena
from loco_suite.tasks.actions import NUM_JOINTS, ActionConfig
from loco_suite.tasks.actuator import ActuatorModel
from loco_suite.tasks.base import LocoTask, TimingConfig
from loco_suite.tasks.commands import (
    STEERING_TIME_CONSTANT_S,
    VALID_GAITS,
    Command,
    CommandSource,
    ConstantCommand,
    SampledCommand,
    steering_displacement,
)
from loco_suite.tasks.cpg import DEFAULT_LOOKAHEADS, CPGConfig
from loco_suite.tasks.locomotion_step import LocomotionStep
from loco_suite.tasks.observation_buffers import OBSERVATION_KEYS, REAR_OBSERVATION_KEYS
from loco_suite.tasks.observations import NoiseConfig
from loco_suite.tasks.perturbations import (
    ThrownCube,
    ThrownObjectConfig,
    ThrowSchedule,
    obstacle_triggers_x,
)
from loco_suite.tasks.randomization import (
    NominalDynamics,
    Randomization,
    RobotIndices,
    apply_dynamics,
    draw_dynamics,
    nominal_dynamics,
)
from loco_suite.tasks.reference import ReferenceBuffer
from loco_suite.tasks.rewards import RewardConfig
from loco_suite.walkers.a1 import A1
from loco_suite.walkers.ray_grid import rear_ray_grid


@dataclass(frozen=True)
class LocomotionConfig:
    """Everything the task does, with the paper's values as defaults.

    command None samples the paper's training distribution per episode. perception=False
    blinds the heightmap (paper ablation) to `blind_heightmap_m`. rear_heightmap (True,
    "hips", "body") adds a rear grid, not in the paper (its Sec. VI future work).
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
    randomization: Randomization | None = None
    """Per-episode dynamics and sensor randomisation (not in the paper); None: nominal."""
    actuator: ActuatorModel | None = None
    """The motors' torque-speed envelope and joint friction (`tasks.actuator`); None: paper's."""
    kp_nm_per_rad: tuple[float, float, float] | None = None
    """PD stiffness (N m/rad) of each leg's (hip, thigh, calf) motors; None: the paper's 100."""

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
        for name in ("observation_latency_steps", "action_latency_steps"):
            latency = getattr(self.randomization, name, None)
            if latency is not None and latency[1] > self.timing.n_substeps:
                raise ValueError(f"randomization.{name} must be at most a control step's "
                                 f"{self.timing.n_substeps} physics steps, got {latency}")

    @property
    def effective_noise(self) -> NoiseConfig:
        if self.noise_scale is None:
            return self.noise
        return NoiseConfig(**{**vars(self.noise), "noise_scale": self.noise_scale})

    def command_source(self) -> CommandSource:
        if self.command is None:
            return SampledCommand(
                frequency_range_hz=self.frequency_range_hz, speed_range_mps=self.speed_range_mps,
                duty_factor_range=(self.duty_factor, self.duty_factor), gait=self.gait)
        if isinstance(self.command, Command):
            return ConstantCommand(self.command)
        return self.command


class Locomotion(LocoTask):
    """Follow a commanded gait frequency and speed by imitating CPG reference contacts.
    Episodes start here; every step runs in a `LocomotionStep`, its own or a batch's."""

    def __init__(self, walker: A1, arena: LocoArena,
                 config: LocomotionConfig = LocomotionConfig()) -> None:
        super().__init__(walker, arena, timing=config.timing)
        self._config = config
        self._commands = config.command_source()
        actions = config.actions
        if config.kp_nm_per_rad is not None:
            walker.set_position_gains(config.kp_nm_per_rad)
        if actions.enable_rate_limit and actions.rate_limit_mode == "physics_step":
            walker.limit_position_error(actions.rate_limit_rad)
        if config.rear_heightmap:
            walker.use_rear_ray_grid(rear_ray_grid(config.rear_heightmap))
        self._cube = self._throws = None
        if config.thrown_objects is not None:
            self._cube = ThrownCube(config.thrown_objects)
            arena.add_free_entity(self._cube)
            self._throws = ThrowSchedule(config.thrown_objects)
        self._rng = np.random.default_rng()
        self._episode_randomization: dict[str, float | list[float]] = {}
        self.episode_initial_phase_rad = 0.0
        """Leg FR's CPG phase at this episode's start (e.g. for `Controller.reset`)."""
        self._nominal: NominalDynamics | None = None  # the model as compiled (after_compile)
        self._robot: RobotIndices | None = None
        self._step: LocomotionStep | None = None
        self._row = 0
        keys = REAR_OBSERVATION_KEYS if config.rear_heightmap else OBSERVATION_KEYS
        self._task_observables = {key: observable.Generic(self._reader(key)) for key in keys}
        for item in self._task_observables.values():
            item.enabled = True

    def _reader(self, key: str) -> Callable[[mjcf.Physics], np.ndarray]:
        """Observable `key`'s value: this world's row of the step's buffer (its episode's
        first observation made on the first read after a reset)."""
        def read(physics: mjcf.Physics) -> np.ndarray:
            step = self.step
            step.observe_reset(self._row)
            return step.observations[key][self._row]
        return read

    @property
    def task_observables(self) -> dict[str, observable.Observable]:
        return self._task_observables

    def observation_row(self) -> dict[str, np.ndarray]:
        """Each task observable's value now: this world's rows of the step's buffers (views),
        what their observables read."""
        step = self.step
        step.observe_reset(self._row)
        return {key: buffer[self._row] for key, buffer in step.observations.items()}

    @property
    def observables(self) -> dict[str, observable.Observable]:
        """The task's observables first (in `OBSERVATION_KEYS` order, the walker's of the
        same name replaced), then the entities' others (disabled unless enabled)."""
        others = {key: item for key, item in super().observables.items()
                  if key not in self._task_observables}
        return {**self._task_observables, **others}

    @property
    def config(self) -> LocomotionConfig:
        return self._config

    @property
    def step(self) -> LocomotionStep:
        """The MDP step this task's world is part of (its own until a batch takes it)."""
        if self._step is None:
            raise RuntimeError("the physics is not compiled yet: reset the environment first")
        return self._step

    def use_step(self, step: LocomotionStep, row: int) -> None:
        """This task's world is row `row` of `step` (a batch's) from now on."""
        self._step, self._row = step, row

    def after_compile(self, physics: mjcf.Physics, random_state: np.random.RandomState) -> None:
        super().after_compile(physics, random_state)
        self.use_step(LocomotionStep([self], [physics]), 0)
        walker = self._walker
        addr = walker.addresses(physics)
        if self._config.actuator is not None:
            physics.model.ptr.dof_frictionloss[addr.dof] = self._config.actuator.friction_loss_nm
        if self._config.randomization is None:
            return
        bodies = physics.bind(walker.mjcf_model.find_all("body")).element_id
        trunk = int(physics.bind(walker.root_body).element_id)
        self._nominal = nominal_dynamics(physics.model.ptr)
        self._robot = RobotIndices(
            trunk=trunk, links=np.array([b for b in bodies if b != trunk]),
            actuators=addr.actuators, joints=np.asarray(physics.bind(walker.joints).element_id),
            dofs=addr.dof, damped=walker.damped_joints)

    @property
    def episode_randomization(self) -> dict[str, float | list[float]]:
        """This episode's draws of `config.randomization` (empty when it is off)."""
        return dict(self._episode_randomization)

    @property
    def command(self) -> Command:
        """The command in force at the current control step."""
        return self.step.commands[self._row]

    @property
    def command_source(self) -> CommandSource:
        return self._commands

    @property
    def target_world(self) -> np.ndarray:
        """This step's target displacement (m), world frame."""
        return self.step.target_world[self._row].copy()

    @property
    def reference(self) -> ReferenceBuffer:
        """The CPG reference (of all the step's worlds; this task's is row `row`)."""
        return self.step.reference

    @property
    def ground_fraction(self) -> np.ndarray:
        """(4,) fraction of the last step's substeps each foot touched the ground."""
        return self.step.ground_fraction[self._row]

    @property
    def reward_terms(self) -> dict[str, float]:
        """The last step's weighted reward terms."""
        return {name: float(value[self._row]) for name, value in self.step.reward_terms.items()}

    @property
    def num_sanitised_actions(self) -> int:
        """Non-finite action entries this episode (each replaced, see `ActionPipeline`)."""
        return int(self.step.num_sanitised[self._row])

    @property
    def diverged(self) -> bool:
        """Whether the physics diverged at the last step (the episode then ends)."""
        return bool(self.step.diverged[self._row])

    def action_spec(self, physics: mjcf.Physics):
        return self.joint_target_spec(self._config.actions.clip_rad)

    def _command_at(self, physics: mjcf.Physics, target_world: np.ndarray,
                    steps_ahead: int) -> tuple[float, float, str]:
        """Command expected `steps_ahead` control steps from now, the base moving as told."""
        dt = self._config.timing.control_timestep_s
        xy = self._walker.base_position(physics)[:2] + steps_ahead * target_world
        c = self._commands(float(physics.data.ptr.time) + steps_ahead * dt, xy)
        return c.frequency_hz, c.duty_factor, c.gait

    def initial_yaw_rad(self, random_state: np.random.RandomState) -> float:
        yaw_range = self._config.initial_yaw_range_rad
        # No draw at range 0, so the paper's task keeps its random stream.
        return float(random_state.uniform(-yaw_range, yaw_range)) if yaw_range else 0.0

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState):
        super().initialize_episode(physics, random_state)
        task_seed, noise_seed, dynamics_seed = np.random.SeedSequence(
            random_state.randint(2**31)).spawn(3)  # the first two as with spawn(2)
        self._rng = np.random.default_rng(task_seed)
        self.step.noise_rngs[self._row] = np.random.default_rng(noise_seed)
        if self._config.randomization is not None:
            draws = draw_dynamics(self._config.randomization,
                                  np.random.default_rng(dynamics_seed), NUM_JOINTS)
            apply_dynamics(physics.model.ptr, physics.data.ptr, self._nominal, self._robot, draws)
            self.step.set_randomization(self._row, draws)
            self._episode_randomization = draws
        self._commands.reset(self._rng)
        xy = self._walker.base_position(physics)[:2]
        command = self._commands(float(physics.data.ptr.time), xy)
        target_world = steering_displacement(xy, command.speed_mps, command.lateral_target_m,
                                             self._config.timing.control_timestep_s,
                                             self._config.steering_time_constant_s)
        phase0 = self.episode_initial_phase_rad = float(self._rng.uniform(-np.pi, np.pi))
        self.step.begin_episode(self._row, command, target_world, phase0,
                                lambda k: self._command_at(physics, target_world, k),
                                self._walker.joint_angles(physics))
        if self._cube is not None:
            self._cube.park(physics)
            self._throws.reset(self._episode_throw_triggers(physics))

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

    def _own_step(self) -> LocomotionStep:
        step = self.step
        if step.num_envs != 1:
            raise RuntimeError("this env is a sub-env of a LocomotionBatch: step the batch")
        return step

    def before_step(self, physics: mjcf.Physics, action, random_state) -> None:
        self._own_step().apply_actions(np.asarray(action, np.float64)[None])

    def throw_if_due(self, physics: mjcf.Physics, base_pos: np.ndarray) -> None:
        """Launch the cube if a trigger was passed (base x, m) or reached (time, s)."""
        if self._throws is not None and self._throws.due(base_pos[0],
                                                         float(physics.data.ptr.time)):
            self._cube.launch(physics, base_pos, side=1.0 if self._rng.random() < 0.5 else -1.0)

    def next_throw_trigger(self) -> tuple[float, float]:
        """(base x m, time s) at which `throw_if_due` launches next (inf, inf without throws
        or with none left): the step asks only the worlds that reach one."""
        return (math.inf, math.inf) if self._throws is None else self._throws.next_trigger()

    def step_physics(self, physics: mjcf.Physics) -> None:
        if not self._own_step().physics(0):
            self._own_step().after_physics(np.ones(1, bool))
            raise self.substep_runner.divergence()

    def after_step(self, physics: mjcf.Physics, random_state) -> None:
        step = self._own_step()
        if not step.diverged[0]:
            step.after_physics(np.zeros(1, bool))

    def get_reward(self, physics: mjcf.Physics) -> float:
        return float(self.step.last_step.reward[self._row])

    def should_terminate_episode(self, physics: mjcf.Physics) -> bool:
        return bool(self.step.last_step.discount[self._row] == 0.0)

    def get_discount(self, physics: mjcf.Physics) -> float:
        return float(self.step.last_step.discount[self._row])
