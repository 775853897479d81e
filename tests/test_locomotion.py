"""The CPG-guided locomotion task on flat ground: observations, rollouts, commands, faults."""

import mujoco
import numpy as np
import pytest

import loco_suite
from loco_suite.tasks import observations as keys
from loco_suite.tasks.commands import Command, ScheduledCommand, to_yaw_frame
from loco_suite.tasks.cpg import CPGConfig, contacts_from_state, cpg_step, get_gait, initial_state
from loco_suite.tasks.observations import paper_observation
from loco_suite.tasks.orientation import heading_components
from loco_suite.tasks.perturbations import (
    ThrownObjectConfig,
    ThrowSchedule,
    obstacle_triggers_x,
)
from loco_suite.tasks.reference import ReferenceBuffer
from loco_suite.tasks.rewards import clearance_points

EXPECTED_SHAPES = {
    keys.BASE_LINEAR_VELOCITY: (3,),
    keys.IMU: (3, 5),
    keys.JOINT_ANGLES: (3, 12),
    keys.REFERENCE_CONTACTS: (5, 4),
    keys.TARGET_DISPLACEMENT: (2,),
    keys.HEIGHTMAP: (192,),
    keys.FOOT_CONTACTS: (4,),
    keys.COMMAND: (5,),
}


def scripted_trot_action(reference_row: np.ndarray) -> np.ndarray:
    """Open-loop trot: flex thigh and knee of each leg whose reference says swing."""
    action = np.zeros((4, 3))
    swing = reference_row < 0
    action[swing, 1] = 0.3
    action[swing, 2] = -0.4
    return action.ravel()


def run(env, steps, action_fn):
    timestep = env.reset()
    observations, rewards = [timestep.observation], []
    for _ in range(steps):
        timestep = env.step(action_fn(timestep.observation))
        observations.append(timestep.observation)
        rewards.append(timestep.reward)
        if timestep.last():
            break
    return observations, rewards, timestep


def trot_policy(observation):
    return scripted_trot_action(observation[keys.REFERENCE_CONTACTS][0])


def test_gait_tasks_registered():
    for gait in ("trot", "walk", "pace", "bound"):
        assert ("a1", f"flat_{gait}") in loco_suite.ALL_TASKS


def test_observation_layout_and_paper_vector():
    env = loco_suite.load("a1", "flat_trot", seed=0)
    observation = env.reset().observation
    assert {k: v.shape for k, v in observation.items()} == EXPECTED_SHAPES
    assert paper_observation(observation).shape == (268,)
    latent = paper_observation(observation, heightmap_encoder=lambda h: h[:32])
    assert latent.shape == (108,)
    np.testing.assert_array_equal(latent[18:30], observation[keys.JOINT_ANGLES][-1])  # newest


def test_scripted_open_loop_trot_rollout():
    command = Command(frequency_hz=2.0, speed_mps=0.6)
    env = loco_suite.load("a1", "flat_trot", seed=1, command=command, noise_scale=0.0)
    observations, rewards, _ = run(env, 200, trot_policy)
    assert len(rewards) == 200  # did not fall
    refs = np.array([o[keys.REFERENCE_CONTACTS] for o in observations])
    feet = np.array([o[keys.FOOT_CONTACTS] for o in observations])
    assert set(np.unique(refs)) == {-1.0, 1.0}
    assert set(np.unique(feet)) <= {-1.0, 1.0}
    assert (feet[50:] < 0).mean() > 0.1  # feet really leave the ground
    # 2 Hz reference: 2 stance onsets per second per leg over the 5 s
    onsets = ((refs[1:, 0] > 0) & (refs[:-1, 0] < 0)).sum(axis=0)
    np.testing.assert_allclose(onsets, 10, atol=1)
    terms = env.task.reward_terms
    assert set(terms) == {"velocity", "stability", "contact", "energy"}
    assert rewards[-1] == pytest.approx(sum(terms.values()))


def test_command_and_config_validation():
    with pytest.raises(ValueError, match="frequency"):
        Command(frequency_hz=0.0)
    with pytest.raises(ValueError, match="frequency"):
        Command(frequency_hz=float("nan"))
    with pytest.raises(ValueError, match="speed"):
        Command(speed_mps=9.0)
    with pytest.raises(ValueError, match="trot"):
        loco_suite.load("a1", "flat_trot", gait="gallop")
    with pytest.raises(ValueError, match="noise_scale"):
        loco_suite.load("a1", "flat_trot", noise_scale=-1.0)
    with pytest.raises(TypeError, match="perception"):
        loco_suite.load("a1", "flat_trot", perceptoin=False)


def test_same_seed_same_rollout_and_different_seeds_differ():
    def rollout(seed):
        env = loco_suite.load("a1", "flat_trot", seed=seed)
        observations, rewards, _ = run(env, 60, trot_policy)
        return np.concatenate([np.concatenate([v.ravel() for v in o.values()])
                               for o in observations]), rewards

    a, rewards_a = rollout(5)
    b, rewards_b = rollout(5)
    c, _ = rollout(6)
    np.testing.assert_array_equal(a, b)
    assert rewards_a == rewards_b
    assert not np.array_equal(a[: c.size], c[: a.size])


def test_blind_heightmap_keeps_shape_and_reads_flat():
    env = loco_suite.load("a1", "flat_trot", seed=0, perception=False, noise_scale=0.0)
    heightmap = env.reset().observation[keys.HEIGHTMAP]
    assert heightmap.shape == (192,)
    np.testing.assert_array_equal(heightmap, 0.27)


def test_noise_scale_changes_only_noisy_sensors():
    clean = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=0.0).reset().observation
    noisy = loco_suite.load("a1", "flat_trot", seed=0, noise_scale=25.0).reset().observation
    assert np.std(noisy[keys.HEIGHTMAP] - clean[keys.HEIGHTMAP]) == pytest.approx(0.125, rel=0.2)
    np.testing.assert_array_equal(noisy[keys.REFERENCE_CONTACTS], clean[keys.REFERENCE_CONTACTS])


def test_thrown_cube_changes_lateral_velocity():
    def lateral_speed(thrown):
        config = ThrownObjectConfig(trigger_time_s=(0.5,)) if thrown else None
        env = loco_suite.load("a1", "flat_trot", seed=2, noise_scale=0.0,
                              command=Command(2.0, 0.6), thrown_objects=config)
        observations, _, _ = run(env, 30, lambda o: np.zeros(12))
        return np.array([abs(o[keys.BASE_LINEAR_VELOCITY][1]) for o in observations])

    assert lateral_speed(True)[21:].max() > lateral_speed(False)[21:].max() + 0.1


def test_physics_divergence_ends_episode_with_flag_and_recovers():
    env = loco_suite.load("a1", "flat_trot", seed=0)
    env.reset()
    env.step(np.zeros(12))
    env.physics.data.qpos[0] = np.nan
    timestep = env.step(np.zeros(12))
    assert timestep.last() and timestep.discount == 0.0
    assert env.task.diverged
    timestep = env.step(np.zeros(12))  # auto-reset
    assert timestep.first() and not env.task.diverged
    assert all(np.isfinite(v).all() for v in timestep.observation.values())


def test_nan_and_huge_actions_are_sanitised():
    env = loco_suite.load("a1", "flat_trot", seed=0)
    env.reset()
    for action in (np.full(12, np.nan), np.full(12, np.inf), np.full(12, 1e6)):
        timestep = env.step(action)
        assert np.isfinite(timestep.reward)
        assert all(np.isfinite(v).all() for v in timestep.observation.values())
    assert env.task.num_sanitised_actions == 24


def test_reference_buffer_follows_a_known_schedule():
    config = CPGConfig()
    trot = get_gait("trot").phase_offsets_rad

    def schedule(k):
        return (2.0 if k < 20 else 3.0), 0.5, "trot"

    buffer = ReferenceBuffer(1, (0, 1, 2, 10, 50), config)
    buffer.reset(0, 0.3, schedule)
    state = np.array([[[z.real, z.imag] for z in initial_state(0.3, "trot")]])
    rows = [contacts_from_state(state)[0]]
    for k in range(50):
        state = cpg_step(state, schedule(k)[0], 0.5, trot, config)
        rows.append(contacts_from_state(state)[0])
    np.testing.assert_array_equal(buffer.reference_contacts()[0],
                                  np.array(rows)[[0, 1, 2, 10, 50]])


def test_scheduled_command_is_applied():
    schedule = ScheduledCommand(
        lambda t, xy: Command(3.0, 0.8) if t < 0.5 else Command(2.0, 0.4))
    env = loco_suite.load("a1", "flat_trot", seed=0, command=schedule)
    env.reset()
    assert env.task.command.frequency_hz == 3.0
    for _ in range(25):
        env.step(np.zeros(12))
    assert env.task.command == Command(2.0, 0.4)


def test_reference_switches_gait_smoothly_trot_to_pace():
    def schedule(k):
        return 2.0, 0.5, "pace"  # pace from now on

    buffer = ReferenceBuffer(1, (0,), CPGConfig())  # no look-ahead: the horizon's end is now
    buffer.reset(0, 0.3, lambda k: (2.0, 0.5, "trot"))
    previous = buffer.horizon_state
    rows = []
    for _ in range(160):  # 4 s
        frequency_hz, duty, gait = schedule(-1)
        buffer.step(np.array([frequency_hz]), np.array([duty]),
                    np.array([get_gait(gait).phase_offsets_rad]))
        assert np.abs(buffer.horizon_state - previous).max() < 0.5  # no jump in the state
        previous = buffer.horizon_state
        rows.append(buffer.reference_contacts()[0, 0])
    late = np.array(rows[-40:])  # last second: the pace relation holds
    np.testing.assert_array_equal(late[:, 0], late[:, 2])  # FR with RR
    np.testing.assert_array_equal(late[:, 1], late[:, 3])  # FL with RL
    assert (late[:, 0] != late[:, 1]).mean() > 0.9  # the two sides alternate


def test_physics_step_rate_limit_configures_the_actuators():
    """rate_limit_mode="physics_step" bounds Kp (q* - q) at 15 N m in MuJoCo; Kd moves to the
    joints' damping. The default bounds the target once per control step instead."""
    default = loco_suite.load("a1", "flat_trot", seed=0)
    default.reset()
    walker = default.task.walker
    np.testing.assert_allclose(default.physics.bind(walker.actuators).forcerange[:, 1], 33.5)
    np.testing.assert_allclose(default.physics.bind(walker.joints).damping, 0.0)

    env = loco_suite.load("a1", "flat_trot", seed=0, actions={"rate_limit_mode": "physics_step"})
    env.reset()
    model = env.physics.model
    walker = env.task.walker
    np.testing.assert_allclose(env.physics.bind(walker.actuators).forcerange[:, 1], 15.0)
    np.testing.assert_allclose(env.physics.bind(walker.joints).damping, np.tile([1.0, 2.0, 2.0], 4))
    assert np.all(model.actuator_biasprm[:, 2] == 0.0)  # no kv in the actuators
    timestep = env.step(np.zeros(12))
    for _ in range(40):
        timestep = env.step(np.full(12, 0.5))
    assert not timestep.last()
    assert np.abs(walker.joint_torques(env.physics)).max() <= 33.5


def test_initial_yaw_is_drawn_within_the_range_and_scored_by_the_heading_term():
    env = loco_suite.load("a1", "flat_trot", seed=0, initial_yaw_range_rad=0.5,
                          reward={"w_heading": 1.0})
    yaws = []
    for _ in range(12):
        env.reset()
        yaw = env.task.walker.base_roll_pitch_yaw(env.physics)[2]
        env.step(np.zeros(12))
        assert env.task.reward_terms["heading"] < 0.0
        yaws.append(yaw)
    assert max(np.abs(yaws)) <= 0.5 and np.std(yaws) > 0.1
    facing = loco_suite.load("a1", "flat_trot", seed=0)
    facing.reset()
    assert facing.task.walker.base_roll_pitch_yaw(facing.physics)[2] == 0.0  # the paper's start
    with pytest.raises(ValueError, match=r"initial_yaw_range_rad must be in \[0, pi\]"):
        loco_suite.load("a1", "flat_trot", initial_yaw_range_rad=4.0)


@pytest.mark.parametrize("time_constant_s, expected_dy_m", [(0.025, -0.0075), (0.5, -0.002)])
def test_target_steers_back_to_the_line_with_the_configured_time_constant(time_constant_s,
                                                                           expected_dy_m):
    """A base 4 cm left of the line: the authors' one-step law (0.025 s) asks for the clipped
    7.5 mm per step (26.6 deg), the default 0.5 s for 4 cm x 0.025 / 0.5 = 2 mm (3.8 deg)."""
    env = loco_suite.load("a1", "flat_trot", seed=0, command=Command(2.0, 0.6),
                          steering_time_constant_s=time_constant_s)
    env.reset()
    env.physics.data.qpos[1] = 0.04
    timestep = env.step(np.zeros(12))
    y = env.physics.data.qpos[1]
    yaw = env.task.walker.base_roll_pitch_yaw(env.physics)[2]
    target = np.asarray(timestep.observation["target_displacement"]).ravel()
    dy = float(np.clip(-y * 0.025 / time_constant_s, -0.0075, 0.0075))
    np.testing.assert_allclose(target, to_yaw_frame([0.015, dy], yaw), atol=1e-9)
    assert dy == pytest.approx(expected_dy_m, abs=3e-4)
    with pytest.raises(ValueError, match="steering_time_constant_s"):
        loco_suite.load("a1", "flat_trot", steering_time_constant_s=0.0)


def test_clearance_term_reads_the_feet_and_the_terrain_ahead():
    env = loco_suite.load("a1", "hurdles_trot", seed=0, height=0.09, reward={"w_clearance": 2.0})
    env.reset()
    task, physics = env.task, env.physics
    for _ in range(20):  # the robot starts a few cm up and settles
        env.step(np.zeros(12))
    walker = task.walker
    feet = walker.foot_bottoms(physics)
    np.testing.assert_allclose(feet[:, 2], 0.0, atol=0.005)  # standing: the soles on the ground
    assert task.reward_terms["clearance"] == 0.0  # nothing rises ahead of the start
    # Move the robot so the first hurdle lies 5-10 cm ahead of the front feet.
    start_x = task.arena.obstacle_intervals_x()[0][0]
    free_x = walker.addresses(physics).free_qpos
    physics.data.qpos[free_x] += start_x - 0.08 - feet[:2, 0].max()
    mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
    feet = walker.foot_bottoms(physics)
    points = clearance_points(feet[:, :2], heading_components(walker.base_quaternion(physics)),
                              task.config.reward)
    foot_z, terrain_z = feet[:, 2], task.step._terrain_heights(points[None])[0]
    assert terrain_z.shape == (4, 4)
    np.testing.assert_allclose(terrain_z[:2].max(axis=1), 0.09)  # the bar, seen ahead
    np.testing.assert_allclose(terrain_z[:, 0], 0.0)  # the ground under every foot
    np.testing.assert_allclose(terrain_z[2:], 0.0)  # the hind feet are 0.36 m further back
    np.testing.assert_allclose(foot_z, walker.foot_bottoms(physics)[:, 2])
    plain = loco_suite.load("a1", "hurdles_trot", seed=0)
    plain.reset()
    plain.step(np.zeros(12))
    assert "clearance" not in plain.task.reward_terms


def test_obstacle_triggers_one_per_obstacle_ahead_of_the_start():
    rng = np.random.default_rng(0)
    intervals = [(2.0, 3.0), (5.0, 6.0), (8.0, 9.0)]
    assert obstacle_triggers_x(intervals, 0.0, (0.4, 0.4), rng) == pytest.approx((1.6, 4.6, 7.6))
    assert obstacle_triggers_x(intervals, 3.0, (0.4, 0.4), rng) == pytest.approx((4.6, 7.6))
    triggers = obstacle_triggers_x(intervals, 0.0, (0.0, 0.4), rng)
    gaps = np.array([start for start, _ in intervals]) - np.array(triggers)
    assert np.all((gaps >= 0.0) & (gaps <= 0.4))


def test_throw_schedule_names_its_next_triggers_and_fires_each_once():
    """`due` fires exactly when the base x or the time reaches `next_trigger` (what a batch
    checks for all its sub-envs at once), once per trigger."""
    schedule = ThrowSchedule(ThrownObjectConfig(trigger_x_m=(3.0,), trigger_time_s=(2.0, 5.0)))
    schedule.reset((1.0,))
    assert schedule.next_trigger() == (1.0, 2.0)
    fired = []
    for x_m, time_s in ((0.5, 0.5), (1.0, 1.0), (1.5, 1.5), (3.2, 2.0), (3.4, 4.0), (9.0, 6.0),
                        (9.5, 7.0)):
        x_next, t_next = schedule.next_trigger()
        reaches = x_m >= x_next or time_s >= t_next
        assert schedule.due(x_m, time_s) == reaches
        fired.append(reaches)
    assert fired == [False, True, False, True, False, True, False]
    assert schedule.next_trigger() == (np.inf, np.inf)
    assert schedule.launches == 3


def test_cube_is_thrown_before_each_hurdle():
    env = loco_suite.load("a1", "hurdles_trot", seed=3,
                          thrown_objects={"before_obstacles_m": [0.0, 0.4]})
    env.reset()
    task, physics = env.task, env.physics
    hurdle_starts = np.array([start for start, _ in task.arena.obstacle_intervals_x()])
    triggers = np.array(task._throws.trigger_x_m)
    assert triggers.shape == hurdle_starts.shape
    assert np.all((hurdle_starts - triggers >= 0.0) & (hurdle_starts - triggers <= 0.4))
    cube = physics.bind(task._cube.mjcf_model.find_all("body")[0])
    env.step(np.zeros(12))
    assert abs(cube.xpos[1]) > 10.0  # parked: the base has not reached the first trigger
    physics.named.data.qpos[:1] = triggers[0] + 0.01  # the trunk's free joint x, past it
    env.step(np.zeros(12))
    base_xy = task.walker.base_position(physics)[:2]
    assert np.linalg.norm(cube.xpos[:2] - base_xy) < 1.2  # launched beside the robot
    assert task._throws.launches == 1


def test_throws_before_obstacles_only_on_the_named_terrains():
    env = loco_suite.load("a1", "mixed_trot", seed=0, thrown_objects={
        "before_obstacles_m": [0.0, 0.4], "before_obstacles_on": ["platforms", "hurdles"]})
    seen = set()
    for _ in range(12):
        env.reset()
        terrain = env.task.arena.current_terrain
        seen.add(terrain)
        has_triggers = len(env.task._throws.trigger_x_m) > 0
        assert has_triggers == (terrain in ("platforms", "hurdles")), terrain
    assert {"stairs", "heightfield"} & seen and {"platforms", "hurdles"} & seen
    stairs = loco_suite.load("a1", "stairs_trot", seed=0, thrown_objects={
        "before_obstacles_m": [0.0, 0.4], "before_obstacles_on": ["hurdles"]})
    stairs.reset()
    assert stairs.task.arena.current_terrain == "stairs"
    assert stairs.task._throws.trigger_x_m == ()


def test_bad_throw_terrains_name_the_valid_ones():
    window = (0.0, 0.4)
    with pytest.raises(ValueError, match="platforms"):
        ThrownObjectConfig(before_obstacles_m=window, before_obstacles_on=("hurdle",))
    for not_names in ("hurdles", 5):
        with pytest.raises(ValueError, match="tuple of terrain names"):
            ThrownObjectConfig(before_obstacles_m=window, before_obstacles_on=not_names)
    with pytest.raises(ValueError, match="needs before_obstacles_m"):
        ThrownObjectConfig(before_obstacles_on=("hurdles",))


def test_bad_throw_window_names_the_field():
    with pytest.raises(ValueError, match="before_obstacles_m"):
        ThrownObjectConfig(before_obstacles_m=(0.4, 0.1))
