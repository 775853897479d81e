"""The 12 x 16 ray heightmap: geometry, flat readings, a 5 cm box, robot ignored."""

import numpy as np
import pytest
from dm_control import mjcf

from loco_suite.arenas import Flat
from loco_suite.walkers import A1, HeightmapScanner, RayGridConfig
from loco_suite.walkers.heightmap import grid_points_local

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
