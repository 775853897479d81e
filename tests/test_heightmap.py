"""The 12 x 16 ray heightmap: geometry, flat readings, a 5 cm box, robot ignored."""

import numpy as np
import pytest
from dm_control import mjcf

from loco_suite.arenas import Flat
from loco_suite.walkers.a1 import A1
from loco_suite.walkers.heightmap import HeightmapScanner
from loco_suite.walkers.ray_grid import RayGridConfig, grid_points_local

BASE_HEIGHT_M = 0.27  # = the rays' aim depth: each ray lands on its grid point


def scan_arena(arena, base_pos=(0.0, 0.0, BASE_HEIGHT_M), yaw=0.0):
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    scanner = HeightmapScanner()
    heights = scanner.scan(physics.model.ptr, physics.data.ptr, np.array(base_pos), yaw)
    return heights, scanner.hit_points(), scanner


def test_grid_geometry_is_the_papers():
    points = grid_points_local(RayGridConfig())
    assert points.shape == (192, 2)
    assert points[:, 0].min() == pytest.approx(0.37 - 0.165)
    assert points[:, 0].max() == pytest.approx(0.37 + 0.165)
    assert points[:, 1].min() == pytest.approx(-0.225)
    # y-major: consecutive indices step along x
    assert points[1, 0] - points[0, 0] == pytest.approx(0.03)
    assert points[12, 1] - points[0, 1] == pytest.approx(0.03)


def test_flat_ground_reads_head_height_everywhere():
    heights, hits, _ = scan_arena(Flat(), yaw=0.7)
    np.testing.assert_allclose(heights, BASE_HEIGHT_M, atol=1e-3)
    np.testing.assert_allclose(hits[:, 2], 0.0, atol=1e-9)


def test_five_cm_box_under_part_of_grid():
    arena = Flat()
    # A 5 cm step starting between grid columns 5 (x = 0.355) and 6 (x = 0.385); the ray to
    # column 6 from the head (x = 0.27, z = 0.27) crosses z = 0.05 at x = 0.364 > 0.36.
    arena.mjcf_model.worldbody.add(
        "geom", type="box", size=(1.0, 1.0, 0.025), pos=(0.36 + 1.0, 0.0, 0.025),
        contype=0, conaffinity=1, group=0,
    )
    heights, _, _ = scan_arena(arena)
    grid = heights.reshape(16, 12)
    np.testing.assert_allclose(grid[:, :6], BASE_HEIGHT_M, atol=1e-3)
    np.testing.assert_allclose(grid[:, 6:], BASE_HEIGHT_M - 0.05, atol=1e-3)


def test_rays_ignore_the_robot():
    arena, walker = Flat(), A1()
    arena.add_free_entity(walker)
    physics = mjcf.Physics.from_mjcf_model(arena.mjcf_model)
    walker.set_pose(physics, position=(0, 0, BASE_HEIGHT_M), quaternion=(1, 0, 0, 0))
    # Swing the front legs forward, right under the ray fan.
    physics.bind(walker.joints).qpos = np.tile([0.0, -0.6, -0.95], 4)
    physics.forward()
    heights = walker.heightmap(physics)
    robot_geoms = set(physics.bind(walker.mjcf_model.find_all("geom")).element_id)
    assert not robot_geoms & set(walker.scanner.last_geom_ids.tolist())
    np.testing.assert_allclose(heights, BASE_HEIGHT_M, atol=1e-3)


def test_readings_are_clipped_to_camera_range():
    heights, _, _ = scan_arena(Flat(), base_pos=(0.0, 0.0, 0.05))
    np.testing.assert_allclose(heights, 0.1)
    heights, _, _ = scan_arena(Flat(), base_pos=(0.0, 0.0, 20.0))
    np.testing.assert_allclose(heights, 8.0)


def env_with_a_flying_cube(task: str, seed: int):
    """`task` a few steps in, a cube thrown (slowly) at the robot and still in the air."""
    import loco_suite

    env = loco_suite.load("a1", task, seed=seed,
                          thrown_objects={"trigger_time_s": (0.0,), "speed_mps": 2.0})
    env.reset()
    for _ in range(3):
        env.step(np.zeros(12))  # launches the cube, slowly
    return env


@pytest.mark.parametrize("task", ["flat_trot", "stairs_trot", "heightfield_trot",
                                  "curriculum_trot", "mixed_trot"])
def test_scan_is_one_multiray_of_the_papers_fan(task):
    """Over random poses (a thrown cube flying) every ray's geom and distance equal one
    `mj_multiRay` of the fan built from the paper's geometry here, the model untouched."""
    import mujoco

    from loco_suite.arenas.base import TERRAIN_GEOM_GROUP

    env = env_with_a_flying_cube(task, seed=1)
    model, data = env.physics.model.ptr, env.physics.data.ptr
    scanner = env.task.walker.scanner
    groups, bvhadr = model.geom_group.copy(), model.body_bvhadr.copy()
    mask = np.zeros(mujoco.mjNGROUP, np.uint8)
    mask[TERRAIN_GEOM_GROUP] = 1
    config = scanner.config
    points = grid_points_local(config)
    rng = np.random.default_rng(0)
    geom_id, dist = np.empty(192, np.int32), np.empty(192)
    ref_id, ref_dist = np.empty(192, np.int32), np.empty(192)
    for _ in range(40):
        base = np.array([rng.uniform(-1.0, 12.0), rng.uniform(-2.0, 2.0),
                         rng.uniform(0.05, 0.6)])
        yaw = rng.uniform(-np.pi, np.pi)
        scanner.cast(model, data, base, yaw, geom_id, dist)
        cos_yaw, sin_yaw = np.cos(yaw), np.sin(yaw)
        head = base + config.head_offset_m * np.array([cos_yaw, sin_yaw, 0.0])
        local = np.column_stack([points[:, 0] - config.head_offset_m, points[:, 1],
                                 np.full(192, -config.aim_depth_m)])
        local /= np.linalg.norm(local, axis=1, keepdims=True)
        dirs = np.column_stack([cos_yaw * local[:, 0] - sin_yaw * local[:, 1],
                                sin_yaw * local[:, 0] + cos_yaw * local[:, 1], local[:, 2]])
        mujoco.mj_multiRay(model, data, head, dirs.reshape(-1), mask, 1, -1, ref_id,
                           ref_dist, None, 192, config.max_range_m / -local[:, 2].max())
        np.testing.assert_array_equal(geom_id, ref_id)
        np.testing.assert_allclose(dist, ref_dist, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(model.geom_group, groups)
        np.testing.assert_array_equal(model.body_bvhadr, bvhadr)
