"""The optional rear heightmap (not in the paper; its Sec. VI future work): geometry, a hurdle
bar under the rear feet reads its height less, the robot's own legs ignored, the task option;
the under-body grid ("body") sees a bar between the legs that no other grid sees."""

import numpy as np
import pytest
from dm_control import mjcf

import loco_suite
from loco_suite.arenas import Flat
from loco_suite.tasks import observations as keys
from loco_suite.walkers.a1 import A1
from loco_suite.walkers.heightmap import HeightmapScanner
from loco_suite.walkers.ray_grid import (
    BODY_RAY_GRID,
    REAR_RAY_GRID,
    RayGridConfig,
    grid_points_local,
)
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


def test_body_grid_extends_the_rear_grid_to_the_front_heightmap():
    points = grid_points_local(BODY_RAY_GRID).reshape(8, 14, 2)
    assert BODY_RAY_GRID.num_rays == 112
    assert points[..., 0].min() == pytest.approx(-0.33)
    assert points[..., 0].max() == pytest.approx(0.19)
    front_near_edge_m = grid_points_local(RayGridConfig())[:, 0].min()
    assert front_near_edge_m == pytest.approx(0.205)
    assert front_near_edge_m - points[..., 0].max() < 0.03  # no 6 cm bar fits between them
    # the first 8 columns of each row are the hips grid's points, in its order
    np.testing.assert_allclose(points[:, :8].reshape(-1, 2), grid_points_local(REAR_RAY_GRID))


def test_bar_between_the_legs_is_seen_by_the_body_grid_only():
    arena = Flat()
    # A 10 cm bar from x = 0.00 to 0.06 under the trunk: between the hips grid (up to -0.05 m)
    # and the front heightmap (from 0.205 m). The body grid's rays fall from above x = -0.07:
    # column 9's (aimed at x = 0.03) meets the bar's near face 8.1 cm up, columns 10 and 11's
    # (x = 0.07, 0.11) cross its top.
    arena.mjcf_model.worldbody.add("geom", type="box", size=(0.03, 1.0, 0.05),
                                   pos=(0.03, 0.0, 0.05), contype=0, conaffinity=1, group=0)
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    base = np.array([0.0, 0.0, BASE_HEIGHT_M])

    def scan(grid: RayGridConfig) -> np.ndarray:
        return HeightmapScanner(grid).scan(physics.model.ptr, physics.data.ptr, base, 0.0)

    np.testing.assert_allclose(scan(RayGridConfig()), BASE_HEIGHT_M, atol=1e-3)
    np.testing.assert_allclose(scan(REAR_RAY_GRID), BASE_HEIGHT_M, atol=1e-3)
    body = scan(BODY_RAY_GRID).reshape(8, 14)
    np.testing.assert_allclose(body[:, 9], BASE_HEIGHT_M - 0.081, atol=1e-3)
    np.testing.assert_allclose(body[:, 10:12], BASE_HEIGHT_M - 0.10, atol=1e-3)
    np.testing.assert_allclose(body[:, :9], BASE_HEIGHT_M, atol=1e-3)
    np.testing.assert_allclose(body[:, 12:], BASE_HEIGHT_M, atol=1e-3)


def test_task_option_body_grid_and_bad_names():
    env = loco_suite.load("a1", "hurdles_trot", seed=0, rear_heightmap="body", noise_scale=0.0)
    rear = env.reset().observation[keys.REAR_HEIGHTMAP]
    assert rear.shape == (112,)
    np.testing.assert_allclose(rear, env.task.walker.base_position(env.physics)[2], atol=1e-6)
    assert batch_incompatibility(env) is None
    with pytest.raises(ValueError, match=r"'hips', 'body'"):
        loco_suite.load("a1", "flat_trot", rear_heightmap="belly")
