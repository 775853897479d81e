"""Terrain arenas: heights against MuJoCo's geometry, per-episode redraws, collision bounds."""

import numpy as np
import pytest
from terrain_probes import compile_arena, ray_heights

from loco_suite.arenas import Heightfield, Hurdles, Platforms, Stairs
from loco_suite.arenas.course import refresh_body_bvh

RAY_TOLERANCE_M = 1e-3
EDGE_MARGIN_M = 2e-3
BALL_RADIUS_M = 0.02
REST_TOLERANCE_M = 2e-3

ARENAS = {
    "platforms": lambda: Platforms(width_m=3.0),
    "platforms_eval": lambda: Platforms(rises_m=(0.09,) * 4),
    "hurdles": lambda: Hurdles(width_m=3.0),
    "stairs": lambda: Stairs(width_m=3.0),
    "heightfield": lambda: Heightfield(max_height_m=0.08),
    "heightfield_1_sample": lambda: Heightfield(samples_per_cell=1, width_m=1.0),
}


def vertical_edges(arena):
    """x and |y| of every vertical face of the arena's terrain."""
    if isinstance(arena, Heightfield):
        return np.array(arena.obstacle_intervals_x()[0]), np.array([arena.hfield.size[1]])
    x = np.concatenate([[b.pos[0] - b.size[0], b.pos[0] + b.size[0]] for b in arena.boxes])
    return x, np.array([arena.boxes[0].size[1]])


def random_points_off_edges(arena, rng, n=400):
    x_edges, y_edges = vertical_edges(arena)
    x = rng.uniform(-0.5, arena.course_end_x_m + 0.5, size=n)
    y = rng.uniform(-1.5 * y_edges[0], 1.5 * y_edges[0], size=n)
    off = ((np.abs(x[:, None] - x_edges[None]) > EDGE_MARGIN_M).all(axis=1)
           & (np.abs(np.abs(y) - y_edges[0]) > EDGE_MARGIN_M))
    return x[off], y[off]


@pytest.mark.parametrize("key", ARENAS)
def test_terrain_height_matches_rays(key):
    arena = ARENAS[key]()
    physics = compile_arena(arena)
    rng = np.random.default_rng(0)
    for seed in (1, 2):
        arena.initialize_episode(physics, np.random.RandomState(seed))
        physics.forward()
        x, y = random_points_off_edges(arena, rng)
        expected = arena.terrain_height(x, y)
        assert expected.shape == x.shape
        assert np.max(expected) > 0.0
        np.testing.assert_allclose(ray_heights(physics, x, y), expected, atol=RAY_TOLERANCE_M)


def test_terrain_height_broadcasts():
    arena = Stairs()
    x = np.linspace(0.0, 5.0, 7)
    assert arena.terrain_height(x[:, None], np.zeros((1, 3))).shape == (7, 3)
    assert np.ndim(arena.terrain_height(2.0, 0.0)) == 0


@pytest.mark.parametrize("key", ["hurdles", "stairs", "heightfield"])
def test_same_seed_same_terrain_new_seed_new_terrain_without_recompiling(key):
    arena = ARENAS[key]()
    physics = compile_arena(arena)
    model_ptr = physics.model.ptr
    x, y = random_points_off_edges(arena, np.random.default_rng(0))

    def terrain(seed):
        arena.initialize_episode(physics, np.random.RandomState(seed))
        physics.forward()
        return arena.terrain_height(x, y), ray_heights(physics, x, y)

    first, first_rays = terrain(3)
    again, _ = terrain(3)
    other, other_rays = terrain(4)
    np.testing.assert_array_equal(first, again)
    assert np.abs(first - other).max() > 0.01
    assert np.abs(first_rays - other_rays).max() > 0.01
    assert physics.model.ptr is model_ptr


def test_prepare_episode_is_seen_at_once_and_written_by_the_hook():
    arena = Hurdles()
    physics = compile_arena(arena)
    arena.prepare_episode(np.random.RandomState(5))
    prepared = arena.box_tops_m
    arena.initialize_episode(physics, np.random.RandomState(6))
    np.testing.assert_array_equal(arena.box_tops_m, prepared)
    np.testing.assert_allclose(physics.bind(arena.boxes).size[:, 2], 0.5 * prepared)
    arena.initialize_episode(physics, np.random.RandomState(6))
    assert not np.array_equal(arena.box_tops_m, prepared)


def test_refreshed_bvh_equals_the_compilers():
    for arena in (Platforms(), Hurdles(), Stairs()):
        add_ball(arena, 1.0, 0.2, 0.5)
        physics = compile_arena(arena)
        compiled = physics.model.bvh_aabb.copy()
        for body_id in range(physics.model.nbody):
            refresh_body_bvh(physics, body_id)
        np.testing.assert_allclose(physics.model.bvh_aabb, compiled, rtol=1e-12, atol=1e-15)


def add_ball(arena, x_m, y_m, z_m, radius_m=BALL_RADIUS_M):
    """A foot-like free body: sphere plus a capsule (two geoms, so MuJoCo uses its midphase)."""
    body = arena.mjcf_model.worldbody.add("body", pos=(x_m, y_m, z_m))
    body.add("freejoint")
    body.add("geom", type="sphere", size=(radius_m,), mass=0.2, contype=1, conaffinity=0)
    body.add("geom", type="capsule", size=(0.005, 0.03), pos=(0, 0, 0.05), mass=0.01,
             contype=1, conaffinity=0)
    return body


def settle(physics, seconds=0.6):
    physics.forward()
    while physics.data.time < seconds:
        physics.step()


@pytest.mark.parametrize("make,difficulty_m", [
    (lambda: Platforms(rises_m=(0.02,)), 0.11),
    (lambda: Platforms(rises_m=(0.11,)), 0.02),
    (lambda: Hurdles(height_m=0.03, n_hurdles=2), 0.08),
    (lambda: Stairs(rise_m=0.03, n_flights=1), 0.09),
])
def test_ball_rests_on_resized_box(make, difficulty_m):
    arena = make()
    x_m = 0.5 * sum(arena.obstacle_intervals_x()[0])
    ball = add_ball(arena, x_m, 0.3, 0.6)
    physics = compile_arena(arena)
    arena.set_difficulty(difficulty_m)
    arena.initialize_episode(physics, np.random.RandomState(0))
    settle(physics)
    top = float(arena.terrain_height(x_m, 0.3))
    assert top == pytest.approx(np.max(arena.box_tops_m))
    assert physics.bind(ball).xpos[2] == pytest.approx(top + BALL_RADIUS_M, abs=REST_TOLERANCE_M)


def test_ball_rests_on_heightfield_cell_tops():
    arena = Heightfield(max_height_m=0.08, length_m=1.0, width_m=1.0)
    spacing = arena.config.sample_spacing_m
    radius = 0.01
    rows = arena.config.cells_xy[1] * arena.config.samples_per_cell
    y_origin = -0.5 * (rows - 1) * spacing
    # Centres of the flat tops of a few cells (2 x 2 samples per cell).
    centres = [(1.5 + (2 * i + 0.5) * spacing, y_origin + (2 * j + 0.5) * spacing)
               for i, j in [(2, 3), (5, 1), (7, 8)]]
    arena.prepare_episode(np.random.RandomState(7))
    # Dropped from 1 cm: faster impacts sink a small sphere below the thin cell's top (soft
    # contacts) before the contact stops it.
    drop_m = 0.01
    balls = [add_ball(arena, x, y, float(arena.terrain_height(x, y)) + radius + drop_m, radius)
             for x, y in centres]
    physics = compile_arena(arena)
    arena.initialize_episode(physics, np.random.RandomState(8))
    settle(physics)
    for ball, (x, y) in zip(balls, centres, strict=True):
        top = float(arena.terrain_height(x, y))
        assert top > 0.0
        assert physics.bind(ball).xpos[2] == pytest.approx(top + radius, abs=REST_TOLERANCE_M)


def test_default_geometry():
    assert Platforms().obstacle_intervals_x() == [(1.5, 3.5), (5.5, 7.5), (9.5, 11.5)]
    np.testing.assert_allclose(Platforms().box_tops_m, [0.02, 0.05, 0.07])
    stairs = Stairs(rise_m=0.05)
    np.testing.assert_allclose(stairs.obstacle_intervals_x()[0], (1.5, 4.9))
    np.testing.assert_allclose(stairs.terrain_height([1.6, 2.5, 3.2, 4.2, 4.8, 5.0], 0.0),
                               [0.05, 0.2, 0.25, 0.15, 0.05, 0.0])
    np.testing.assert_allclose(stairs.flight_rises_m(), [0.05] * 3)
    hurdles = Hurdles()
    assert hurdles.obstacle_intervals_x()[1] == pytest.approx((3.5, 3.56))
    assert np.all((hurdles.box_tops_m >= 0.03) & (hurdles.box_tops_m <= 0.06))
    field = Heightfield()
    assert field.obstacle_intervals_x() == [(1.5, pytest.approx(7.45))]
    assert field.course_end_x_m == pytest.approx(7.45)
    for arena in (Platforms(), Hurdles(), Stairs(), field):
        assert arena.course_end_x_m == pytest.approx(arena.obstacle_intervals_x()[-1][1])


def test_heightfield_grid_matches_cells():
    physics = compile_arena(Heightfield())
    assert (physics.model.hfield_ncol[0], physics.model.hfield_nrow[0]) == (120, 80)
    spacing = 2 * physics.model.hfield_size[0, 0] / (physics.model.hfield_ncol[0] - 1)
    assert spacing == pytest.approx(0.05)


def test_set_difficulty_applies_next_episode():
    for arena, height in ((Platforms(), 0.09), (Hurdles(), 0.06), (Stairs(), 0.09)):
        physics = compile_arena(arena)
        arena.set_difficulty(height)
        arena.initialize_episode(physics, np.random.RandomState(0))
        top = np.max(physics.bind(arena.boxes).size[:, 2]) * 2
        expected = height * (arena.config.n_steps if isinstance(arena, Stairs) else 1)
        assert top == pytest.approx(expected)
    field = Heightfield()
    physics = compile_arena(field)
    field.set_difficulty(0.08)
    field.initialize_episode(physics, np.random.RandomState(0))
    assert 0.07 < field.sample_heights_m.max() <= 0.08
    with pytest.raises(ValueError, match="elevation_m"):
        field.set_difficulty(0.2)


@pytest.mark.parametrize("make,match", [
    (lambda: Platforms(rises_m=()), "non-empty"),
    (lambda: Platforms(rises_m=(0.05, -0.01)), "> 0"),
    (lambda: Platforms(length_m=0.0), "length_m must be > 0"),
    (lambda: Platforms(spacing_m=1.0), "spacing_m must be > length_m"),
    (lambda: Platforms(rises_m=(0.05,) * 12), "beyond the ground"),
    (lambda: Hurdles(height_range_m=(0.06, 0.03)), "0 < low <= high"),
    (lambda: Hurdles(height_m=-0.01), "height_m must be > 0"),
    (lambda: Hurdles(run_m=0.0), "run_m must be > 0"),
    (lambda: Stairs(run_m=0.0), "run_m must be > 0"),
    (lambda: Stairs(rise_range_m=(0.0, 0.05)), "0 < low <= high"),
    (lambda: Stairs(n_steps=0), "n_steps must be >= 1"),
    (lambda: Heightfield(max_height_m=-0.01), r"max_height_m must be in \[0"),
    (lambda: Heightfield(max_height_m=0.2), "elevation_m"),
    (lambda: Heightfield(cell_m=0.0), "cell_m must be > 0"),
    (lambda: Heightfield(length_m=0.25), "whole number"),
])
def test_bad_parameters_raise(make, match):
    with pytest.raises(ValueError, match=match):
        make()
