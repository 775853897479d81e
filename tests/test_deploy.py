"""The deploy controller: no simulator inside, the env loop's actions, elevation-map readings."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import loco_suite
from loco_suite.arenas.terrain_configs import StairsConfig
from loco_suite.deploy import Controller, ControllerConfig, OnnxPolicy, Reading
from loco_suite.deploy.sim_loop import SimLoop
from loco_suite.tasks.commands import Command
from loco_suite.tasks.observations import policy_observation
from loco_suite.walkers.a1 import StateAddresses
from loco_suite.walkers.ray_grid import RayFan, RayGridConfig, fill_holes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
PRETRAINED = os.path.join(ROOT, "agents", "pretrained")
COMMAND = Command(frequency_hz=2.0, speed_mps=0.6)
STEPS = 120  # 3 s: onto the first stairs


def _policy(name: str) -> OnnxPolicy:
    pytest.importorskip("onnxruntime")
    return OnnxPolicy(os.path.join(PRETRAINED, name, "policy.onnx"))


def _env(name: str, seed: int = 3):
    """7 cm stairs as `name` was trained for them, noise off (a robot's own noise is real)."""
    config = ControllerConfig.from_manifest(os.path.join(PRETRAINED, name))
    return loco_suite.load("a1", "stairs_trot", seed=seed, noise_scale=0.0, command=COMMAND,
                           terrain_config=StairsConfig(rise_m=0.07),
                           rear_heightmap=config.rear_heightmap,
                           steering_time_constant_s=config.steering_time_constant_s)


def _reading(env, heightmaps) -> Reading:
    """What the robot's sensors read now (the true base state as the estimate)."""
    data, addr = env.physics.data.ptr, StateAddresses(env.task.walker, env.physics)
    free, dof = addr.free_qpos, addr.free_dof
    return Reading(joint_angles_rad=data.qpos[addr.qpos], orientation_quat=data.qpos[free + 3:
                   free + 7], angular_velocity_radps=data.qvel[dof + 3:dof + 6],
                   base_position_m=data.qpos[free:free + 3], base_velocity_mps=data.qvel[dof:
                   dof + 3], foot_forces_n=data.sensordata[addr.touch], **heightmaps)


def test_the_controller_imports_and_runs_without_mujoco_or_dm_control():
    script = textwrap.dedent("""
        import sys
        class Blocked:
            def find_spec(self, name, path=None, target=None):
                if name.split(".")[0] in ("mujoco", "dm_control", "dm_env", "torch"):
                    raise ImportError("blocked: " + name)
        sys.meta_path.insert(0, Blocked())
        import numpy as np
        from loco_suite.deploy import Controller, Reading
        from loco_suite.tasks.commands import Command
        controller = Controller(lambda x: np.zeros(12))
        controller.reset()
        flat = lambda xy: np.zeros(xy.shape[:-1])
        quat = np.array([1.0, 0.0, 0.0, 0.0])
        front, _ = controller.heightmaps(flat, np.array([0.0, 0.0, 0.27]), quat)
        reading = Reading(np.tile([0.0, 0.67, -1.25], 4), quat, np.zeros(3),
                          np.array([0.0, 0.0, 0.27]), np.zeros(3), np.full(4, 20.0), front)
        for _ in range(3):
            targets = controller.step(reading, Command(2.0, 0.6))
        print(targets.shape, round(float(front.mean()), 6), controller.input_size)
    """)
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                            cwd=ROOT, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.split() == ["(12,)", "0.27", "268"]


@pytest.mark.parametrize("name", ["trot", "trot_rear"])
def test_recorded_episode_replays_to_the_env_loops_joint_targets(name):
    """The env loop's episode, its sensors recorded at every step, fed to a controller: the
    same joint targets, bit for bit."""
    policy, env = _policy(name), _env(name)
    timestep = env.reset()
    addr = StateAddresses(env.task.walker, env.physics)
    readings, targets = [], []
    for _ in range(STEPS):
        rear = timestep.observation.get("a1/rear_heightmap")
        readings.append(_reading(env, {"heightmap_m": timestep.observation["a1/heightmap"],
                                       "rear_heightmap_m": rear}))
        timestep = env.step(policy(policy_observation(timestep.observation)))
        targets.append(env.physics.data.ctrl[addr.actuators].copy())
    assert env.task.walker.base_position(env.physics)[0] > 1.4  # walked onto the stairs
    controller = Controller(policy, ControllerConfig.from_task(env.task.config))
    controller.reset(env.task.episode_initial_phase_rad)
    replayed = [controller.step(reading, COMMAND) for reading in readings]
    np.testing.assert_array_equal(np.array(replayed), np.array(targets))


def test_sim_loop_without_latency_is_the_env_loop():
    """Driving the physics only through the controller (MuJoCo's ray cast as the map) steps
    the robot exactly as the env does."""
    policy = _policy("trot")
    env = _env("trot")
    timestep = env.reset()
    addr = StateAddresses(env.task.walker, env.physics)
    targets = []
    for _ in range(STEPS):
        timestep = env.step(policy(policy_observation(timestep.observation)))
        targets.append(env.physics.data.ctrl[addr.actuators].copy())
    other = _env("trot")
    loop = SimLoop(other, Controller(policy, ControllerConfig.from_task(other.task.config)),
                   heightmap="rays")
    trace = loop.run(COMMAND, STEPS)
    np.testing.assert_array_equal(trace.joint_targets_rad, np.array(targets))


@pytest.mark.parametrize("latency_steps", [(0, 0), (5, 5), (10, 10)])
def test_through_the_interface_with_latency_the_robot_climbs_the_stairs(latency_steps):
    """Elevation-map heightmaps and 0 / 10 / 20 ms of latency (split between sensing and
    actuation): the shipped trot crosses the first 7 cm stairs, up and down, without
    falling and near its speed."""
    policy = _policy("trot")
    env = _env("trot", seed=0)
    observation_steps, action_steps = latency_steps
    loop = SimLoop(env, Controller(policy, ControllerConfig.from_task(env.task.config)),
                   observation_latency_steps=observation_steps, action_latency_steps=action_steps)
    trace = loop.run(COMMAND, 440)  # 11 s
    assert not trace.fell
    assert trace.base_position_m[-1, 0] > env.task.arena.obstacle_intervals_x()[0][1]
    speed = np.mean(trace.base_velocity_mps[40:, 0])
    assert 0.45 < speed < 0.75


def test_sim_loop_refuses_latency_beyond_a_control_step_and_unknown_maps():
    env = _env("trot")
    controller = Controller(lambda x: np.zeros(12))
    with pytest.raises(ValueError, match=r"action_latency_steps must be in \[0, 25\)"):
        SimLoop(env, controller, action_latency_steps=25)
    with pytest.raises(ValueError, match="heightmap must be one of"):
        SimLoop(env, controller, heightmap="lidar")


def test_elevation_readings_match_the_ray_cast():
    """On flat ground the elevation map reads as the rays do; in front of a stairs step every
    ray is within one march step of MuJoCo's cast, most exact."""
    env = _env("trot")
    env.reset()
    walker, physics = env.task.walker, env.physics
    arena = env.task.arena
    elevation = lambda xy: arena.terrain_height(xy[..., 0], xy[..., 1])  # noqa: E731
    fan = RayFan(RayGridConfig())
    start = arena.obstacle_intervals_x()[0][0]
    for x, exact in ((0.0, True), (start - 0.4, False), (start - 0.3, False)):
        base = np.array([x, 0.02, 0.3])
        cast = walker.scanner.scan(physics.model.ptr, physics.data.ptr, base, 0.1)
        marched = fan.elevation_readings(elevation, base, 0.1)
        if exact:
            np.testing.assert_allclose(marched, cast, atol=1e-9)
        else:
            assert np.max(np.abs(marched - cast)) <= 0.01 + 1e-9
            assert np.mean(np.abs(marched - cast) < 1e-9) > 0.5
            assert np.any(cast < 0.27)  # the step is in view


def test_elevation_holes_are_in_painted_from_their_column():
    """Half the map unseen: those rays take the seen half's reading of their column, a 5 cm
    step ahead included; a map with nothing seen reads max range (misses)."""
    fan = RayFan(RayGridConfig())
    step = lambda xy: np.where(xy[..., 0] > 0.4, 0.05, 0.0)  # noqa: E731
    half = lambda xy: np.where(xy[..., 1] > 0.0, np.nan, step(xy))  # noqa: E731
    base = np.array([0.0, 0.0, 0.27])
    np.testing.assert_allclose(fan.elevation_readings(half, base, 0.0),
                               fan.elevation_readings(step, base, 0.0), atol=1e-9)
    assert np.any(np.isclose(fan.elevation_readings(half, base, 0.0), 0.22))
    unseen = fan.elevation_readings(lambda xy: np.full(xy.shape[:-1], np.nan), base, 0.0)
    np.testing.assert_array_equal(unseen, RayGridConfig().max_range_m)


def test_fill_holes_keeps_edges_across_the_path():
    """A riser across y at ix = 6 (0.27 m before it, 0.20 m after): holes anywhere but a
    whole column come back exact; a whole unseen column takes its nearest column's."""
    grid = RayGridConfig()
    truth = np.tile(np.where(np.arange(12) < 6, 0.27, 0.20), (16, 1)).ravel()
    holes = np.random.default_rng(0).random(truth.size) < 0.4
    holes.reshape(16, 12)[0] = True  # a whole row
    np.testing.assert_array_equal(fill_holes(np.where(holes, 8.0, truth), holes, grid), truth)
    column = np.zeros((16, 12), bool)
    column[:, 5] = True
    filled = fill_holes(np.where(column.ravel(), 8.0, truth), column.ravel(), grid)
    np.testing.assert_array_equal(filled.reshape(16, 12)[:, 5], 0.27)  # ties: the nearer the robot


def test_bad_readings_and_mismatched_policies_are_refused():
    good = dict(joint_angles_rad=np.zeros(12), orientation_quat=[1.0, 0, 0, 0],
                angular_velocity_radps=np.zeros(3), base_position_m=np.zeros(3),
                base_velocity_mps=np.zeros(3), foot_forces_n=np.zeros(4),
                heightmap_m=np.full(192, 0.27))
    with pytest.raises(ValueError, match="joint_angles_rad must be 12 finite floats"):
        Reading(**{**good, "joint_angles_rad": np.zeros(11)})
    with pytest.raises(ValueError, match="base_velocity_mps must be 3 finite floats"):
        Reading(**{**good, "base_velocity_mps": [np.nan, 0.0, 0.0]})
    controller = Controller(lambda x: np.zeros(12))
    with pytest.raises(ValueError, match="heightmap_m has 100 readings, the grid 192"):
        controller.step(Reading(**{**good, "heightmap_m": np.zeros(100)}), COMMAND)
    with pytest.raises(ValueError, match="observes no rear heightmap"):
        controller.step(Reading(**good, rear_heightmap_m=np.zeros(112)), COMMAND)
    with pytest.raises(ValueError, match="the policy takes 380 floats"):
        Controller(_policy("trot_rear"))
    with pytest.raises(ValueError, match="rear_heightmap must be True, False or one of"):
        ControllerConfig(rear_heightmap="tail")
    with pytest.raises(FileNotFoundError, match="no policy file"):
        OnnxPolicy(os.path.join(PRETRAINED, "trot", "missing.onnx"))


def test_manifests_give_each_policy_its_task():
    trot = ControllerConfig.from_manifest(os.path.join(PRETRAINED, "trot"))
    rear = ControllerConfig.from_manifest(os.path.join(PRETRAINED, "trot_rear", "policy.onnx"))
    assert (trot.rear_heightmap, trot.steering_time_constant_s) == (False, 0.025)
    assert (rear.rear_heightmap, rear.steering_time_constant_s) == ("body", 0.5)
    assert Controller(_policy("trot_rear"), rear).input_size == 380


def test_a_manifests_joint_ranges_keep_a_limit_aware_policys_targets_inside(tmp_path):
    """A policy trained with `joint_limit_margin_rad` ships its robot's joint ranges in the
    manifest (`agents.ship`), and the controller keeps every target that far inside them."""
    with open(os.path.join(PRETRAINED, "trot", "manifest.json")) as f:
        manifest = json.load(f)
    low, high = [-0.8] * 12, [0.8] * 12
    manifest["config"]["task_kwargs"]["actions"] = {"joint_limit_margin_rad": 0.05}
    manifest["joint_range_rad"] = [low, high]
    with open(tmp_path / "manifest.json", "w") as f:
        json.dump(manifest, f)
    config = ControllerConfig.from_manifest(str(tmp_path))
    assert config.actions.joint_limit_margin_rad == 0.05
    assert config.joint_range_rad == (tuple(low), tuple(high))
    controller = Controller(lambda x: np.full(12, 1.0), config)  # the largest action
    reading = Reading(joint_angles_rad=np.full(12, 0.7), orientation_quat=[1.0, 0, 0, 0],
                      angular_velocity_radps=np.zeros(3), base_position_m=np.zeros(3),
                      base_velocity_mps=np.zeros(3), foot_forces_n=np.zeros(4),
                      heightmap_m=np.full(192, 0.27))  # joints 0.1 rad short of the bound
    targets = [controller.step(reading, COMMAND) for _ in range(40)]
    assert np.max(targets) == pytest.approx(0.75)  # 0.05 rad inside it, not 0.85
    assert config.kp_nm_per_rad is None  # the paper's gains on the motor drivers
    manifest["config"]["task_kwargs"]["kp_nm_per_rad"] = [100.0, 100.0, 200.0]
    with open(tmp_path / "manifest.json", "w") as f:
        json.dump(manifest, f)
    assert ControllerConfig.from_manifest(str(tmp_path)).kp_nm_per_rad == (100.0, 100.0, 200.0)
