"""The optional rear heightmap (not in the paper; its Sec. VI future work): geometry, a hurdle
bar under the rear feet reads its height less, the robot's own legs ignored, the task option."""

import numpy as np
import pytest
from dm_control import mjcf

import loco_suite
from loco_suite.arenas import Flat
from loco_suite.tasks import observations as keys
from loco_suite.walkers import A1, HeightmapScanner
from loco_suite.walkers.heightmap import REAR_RAY_GRID, grid_points_local
from loco_suite.wrappers.locomotion_batch import batch_incompatibility

BASE_HEIGHT_M = 0.27  # = the rays' aim depth: each ray lands on its grid point


def test_rear_grid_spans_the_rear_feet():
    points = grid_points_local(REAR_RAY_GRID)
    assert points.shape == (64, 2)
    assert points[:, 0].min() == pytest.approx(-0.19 - 0.14)
    assert points[:, 0].max() == pytest.approx(-0.19 + 0.14)
    assert points[:, 1].max() == pytest.approx(0.14)
    assert points[1, 0] - points[0, 0] == pytest.approx(0.04)  # finer than a 6 cm bar


def test_hurdle_bar_under_the_rear_grid_reads_its_height_less():
    arena = Flat()
    # A 6 cm deep, 8 cm high bar from x = -0.21 to -0.15: grid columns 3 (x = -0.21, on its
    # near face) and 4 (x = -0.17) land on it; the rays fall from z = 0.27 above x = -0.19,
    # so column 3's ray meets the top at x = -0.2041 and column 2's (x = -0.25) misses it.
    arena.mjcf_model.worldbody.add("geom", type="box", size=(0.03, 1.0, 0.04),
                                   pos=(-0.18, 0.0, 0.04), contype=0, conaffinity=1, group=0)
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    scanner = HeightmapScanner(REAR_RAY_GRID)
    heights = scanner.scan(physics.model.ptr, physics.data.ptr,
                           np.array([0.0, 0.0, BASE_HEIGHT_M]), 0.0).reshape(8, 8)
    np.testing.assert_allclose(heights[:, 3:5], BASE_HEIGHT_M - 0.08, atol=1e-3)
    np.testing.assert_allclose(heights[:, [0, 1, 2, 5, 6, 7]], BASE_HEIGHT_M, atol=1e-3)


def test_rear_rays_ignore_the_robots_legs():
    arena, walker = Flat(), A1()
    arena.add_free_entity(walker)
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    walker.set_pose(physics, position=(0, 0, BASE_HEIGHT_M), quaternion=(1, 0, 0, 0))
    physics.bind(walker.joints).qpos = np.tile([0.0, 0.9, -1.8], 4)  # rear feet in the fan
    physics.forward()
    heights = walker.rear_heightmap(physics)
    robot_geoms = set(physics.bind(walker.mjcf_model.find_all("geom")).element_id)
    assert not robot_geoms & set(walker.rear_scanner.last_geom_ids.tolist())
    np.testing.assert_allclose(heights, BASE_HEIGHT_M, atol=1e-3)


def test_task_option_observes_the_rear_terrain():
    env = loco_suite.load("a1", "hurdles_trot", seed=0, height=0.08, rear_heightmap=True,
                          noise_scale=0.0)
    timestep = env.reset()
    rear = timestep.observation[keys.REAR_HEIGHTMAP]
    assert rear.shape == (64,)
    base_z = env.task.walker.base_position(env.physics)[2]
    np.testing.assert_allclose(rear, base_z, atol=1e-6)  # flat ground at the start
    assert batch_incompatibility(env) is None  # LocomotionBatch steps it too
    plain = loco_suite.load("a1", "hurdles_trot", seed=0)
    assert keys.REAR_HEIGHTMAP not in plain.reset().observation
    blind = loco_suite.load("a1", "flat_trot", seed=0, rear_heightmap=True, perception=False,
                            noise_scale=0.0)
    np.testing.assert_allclose(blind.reset().observation[keys.REAR_HEIGHTMAP], 0.27)
