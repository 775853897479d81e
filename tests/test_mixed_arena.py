"""MixedTerrain: any terrain at any height per episode, in one compiled model."""

import numpy as np
import pytest
from dm_control import composer
from terrain_probes import compile_arena, ray_heights

from loco_suite.arenas import Heightfield, Hurdles, Platforms, Stairs, course
from loco_suite.arenas.layouts import stairs_flight_rises_m
from loco_suite.arenas.mixed import MixedTerrain
from loco_suite.arenas.terrain_configs import (
    HeightfieldConfig,
    HurdlesConfig,
    PlatformsConfig,
    StairsConfig,
)
from loco_suite.arenas.terrain_kinds import TERRAIN_NAMES
from loco_suite.tasks.curriculum import Curriculum

RAY_TOLERANCE_M = 1e-3
EDGE_MARGIN_M = 2e-3
BALL_RADIUS_M = 0.02
REST_TOLERANCE_M = 2e-3
NARROW = {"platforms": PlatformsConfig(width_m=3.0), "hurdles": HurdlesConfig(width_m=3.0),
          "stairs": StairsConfig(width_m=3.0), "heightfield": HeightfieldConfig()}
"""Configs with 3 m wide boxes (4 m wide heightfield), so random points cover every edge."""
HEIGHTS = {"platforms": 0.09, "hurdles": 0.08, "stairs": 0.07, "heightfield": 0.08}


def make_arena(terrains=TERRAIN_NAMES, **kwargs):
    configs = {t: NARROW[t] for t in terrains}
    return MixedTerrain(terrains, **configs, **kwargs)


def current_edges(arena):
    """x and |y| of every vertical face of the current terrain."""
    if arena.current_terrain == "heightfield":
        return (np.array(arena.obstacle_intervals_x()[0]),
                arena.heightfield_grid.half_size_xy_m[1])
    layout = arena.box_layout
    return np.concatenate([layout.x_start_m, layout.x_end_m]), 0.5 * layout.width_m


def points_off_edges(arena, rng, n=600):
    """Random points over every terrain's course (not only the current one's), off the
    current terrain's edges."""
    x_edges, y_edge = current_edges(arena)
    x = rng.uniform(-0.5, 16.5, size=n)
    y = rng.uniform(-2.5, 2.5, size=n)
    off = ((np.abs(x[:, None] - x_edges[None]) > EDGE_MARGIN_M).all(axis=1)
           & (np.abs(np.abs(y) - y_edge) > EDGE_MARGIN_M))
    return x[off], y[off]


def check_rays(arena, physics, rng):
    physics.forward()
    x, y = points_off_edges(arena, rng)
    expected = arena.terrain_height(x, y)
    assert np.max(expected) > 0.0
    np.testing.assert_allclose(ray_heights(physics, x, y), expected, atol=RAY_TOLERANCE_M)


@pytest.mark.parametrize("terrain", TERRAIN_NAMES)
def test_terrain_height_matches_rays_after_switching(terrain):
    arena = make_arena()
    physics = compile_arena(arena)
    model_ptr, ngeom = physics.model.ptr, physics.model.ngeom
    rng = np.random.default_rng(0)
    others = [t for t in TERRAIN_NAMES if t != terrain]
    # Every other terrain first (so stray geometry of each would show), then this one at its
    # default heights and at a chosen height.
    for episode, (name, height) in enumerate(
            [(t, None) for t in others] + [(terrain, None), (terrain, HEIGHTS[terrain])]):
        arena.select(name, height)
        arena.initialize_episode(physics, np.random.RandomState(episode))
        assert (arena.current_terrain, arena.current_height_m) == (name, height)
        check_rays(arena, physics, rng)
    assert physics.model.ptr == model_ptr and physics.model.ngeom == ngeom


def test_heights_follow_the_selection():
    arena = make_arena()
    rs = np.random.RandomState(0)
    arena.select("platforms", 0.09)
    arena.prepare_episode(rs)
    np.testing.assert_allclose(arena.box_tops_m, [0.09] * 3)
    arena.select("platforms")
    arena.prepare_episode(rs)
    np.testing.assert_allclose(arena.box_tops_m, [0.02, 0.05, 0.07])
    arena.select("hurdles", 0.06)
    arena.prepare_episode(rs)
    np.testing.assert_allclose(arena.box_tops_m, [0.06] * 8)
    arena.select("hurdles")
    arena.prepare_episode(rs)
    assert np.all((arena.box_tops_m >= 0.03) & (arena.box_tops_m <= 0.06))
    assert np.ptp(arena.box_tops_m) > 0
    arena.select("stairs", 0.05)
    arena.prepare_episode(rs)
    np.testing.assert_allclose(
        stairs_flight_rises_m(arena.current_config, arena.box_tops_m), [0.05] * 3)
    assert arena.terrain_height(3.2, 0.0) == pytest.approx(0.25)
    arena.select("heightfield", 0.08)
    arena.prepare_episode(rs)
    assert 0.07 < arena.sample_heights_m.max() <= 0.08
    assert arena.box_tops_m.size == 0
    assert arena.course_end_x_m == pytest.approx(7.45)
    assert arena.obstacle_intervals_x() == [(1.5, pytest.approx(7.45))]


def test_select_applies_to_the_next_episode_only_unless_selection_fn_is_none():
    arena = make_arena(selection_fn=lambda rs: ("hurdles", 0.04))
    rs = np.random.RandomState(0)
    arena.select("stairs", 0.05)
    arena.prepare_episode(rs)
    assert (arena.current_terrain, arena.current_height_m) == ("stairs", 0.05)
    arena.prepare_episode(rs)
    assert (arena.current_terrain, arena.current_height_m) == ("hurdles", 0.04)
    sticky = make_arena(selection_fn=None)
    assert sticky.current_terrain == "platforms"
    sticky.select("stairs", 0.05)
    for _ in range(3):
        sticky.prepare_episode(rs)
        assert (sticky.current_terrain, sticky.current_height_m) == ("stairs", 0.05)


class _ArenaOnlyTask(composer.Task):
    """A composer task whose whole model is the arena; draws the terrain first, like the
    loco_suite tasks."""

    def __init__(self, arena):
        self._arena = arena

    @property
    def root_entity(self):
        return self._arena

    def initialize_episode(self, physics, random_state):
        self._arena.prepare_episode(random_state)

    def get_reward(self, physics):
        return 0.0


def test_composer_resets_switch_terrain_in_the_same_physics():
    arena = make_arena()
    env = composer.Environment(_ArenaOnlyTask(arena), time_limit=0.01, random_state=3,
                               recompile_mjcf_every_episode=False)
    env.reset()
    physics, model_ptr = env.physics, env.physics.model.ptr
    rng = np.random.default_rng(1)
    seen = set()
    for _ in range(12):
        env.reset()
        seen.add(arena.current_terrain)
        assert env.physics is physics and physics.model.ptr == model_ptr
        check_rays(arena, physics, rng)
    assert seen == set(TERRAIN_NAMES)


def add_ball(arena, x_m=0.0, y_m=0.3, z_m=1.0, radius_m=BALL_RADIUS_M):
    """A foot-like free body: sphere plus a capsule (two geoms, so MuJoCo uses its midphase)."""
    body = arena.mjcf_model.worldbody.add("body", pos=(x_m, y_m, z_m))
    body.add("freejoint")
    body.add("geom", type="sphere", size=(radius_m,), mass=0.2, contype=1, conaffinity=0)
    body.add("geom", type="capsule", size=(0.005, 0.03), pos=(0, 0, 0.05), mass=0.01,
             contype=1, conaffinity=0)
    return body


def drop_ball(physics, ball, x_m, y_m, z_m, seconds=0.6):
    physics.reset()
    joint = physics.bind(ball.freejoint)
    physics.data.qpos[joint.qposadr:joint.qposadr + 7] = (x_m, y_m, z_m, 1.0, 0.0, 0.0, 0.0)
    physics.forward()
    while physics.data.time < seconds:
        physics.step()
    return float(physics.bind(ball).xpos[2])


@pytest.mark.parametrize("before,after,height_m,box", [
    ("platforms", "stairs", 0.09, -5),    # the last flight's landing: a box parked before
    ("stairs", "hurdles", 0.08, -1),      # the last hurdle: a stairs tread before
    ("heightfield", "platforms", 0.11, 1),
    ("hurdles", "platforms", 0.02, 2),
])
def test_ball_rests_on_a_box_of_the_new_layout(before, after, height_m, box):
    arena = make_arena()
    ball = add_ball(arena)
    physics = compile_arena(arena)
    arena.select(before, HEIGHTS[before])
    arena.initialize_episode(physics, np.random.RandomState(0))
    arena.select(after, height_m)
    arena.initialize_episode(physics, np.random.RandomState(1))
    layout = arena.box_layout
    x_m = 0.5 * (layout.x_start_m[box] + layout.x_end_m[box])
    top = float(arena.terrain_height(x_m, 0.3))
    assert top == pytest.approx(arena.box_tops_m[box]) and top > 0
    z = drop_ball(physics, ball, x_m, 0.3, top + BALL_RADIUS_M + 0.03)
    assert z == pytest.approx(top + BALL_RADIUS_M, abs=REST_TOLERANCE_M)


def test_heightfield_is_parked_when_not_selected():
    arena = make_arena(("heightfield", "hurdles"))
    ball = add_ball(arena)
    physics = compile_arena(arena)
    arena.select("heightfield", 0.08)
    arena.initialize_episode(physics, np.random.RandomState(0))
    # Over the patch, between hurdles 2 and 3 (x 3.56-5.5), off the hurdles: cells, then flat.
    rng = np.random.default_rng(0)
    x, y = rng.uniform(3.7, 5.4, 200), rng.uniform(-1.9, 1.9, 200)
    physics.forward()
    on_cells = ray_heights(physics, x, y)
    np.testing.assert_allclose(on_cells, arena.terrain_height(x, y), atol=RAY_TOLERANCE_M)
    assert np.mean(on_cells) > 0.02
    arena.select("hurdles", 0.05)
    arena.initialize_episode(physics, np.random.RandomState(1))
    physics.forward()
    np.testing.assert_allclose(ray_heights(physics, x, y), 0.0, atol=1e-9)
    np.testing.assert_array_equal(arena.terrain_height(x, y), 0.0)
    hfield_id = physics.bind(arena.heightfield_geom).element_id
    assert physics.model.geom_pos[hfield_id, 1] == course.PARK_Y_M
    # A foot-like ball over where the tallest cells were lands on the ground.
    assert drop_ball(physics, ball, 4.5, 0.5, 0.1) == pytest.approx(BALL_RADIUS_M,
                                                                      abs=REST_TOLERANCE_M)


def test_unused_boxes_are_parked_with_small_bounds():
    arena = make_arena()
    physics = compile_arena(arena)
    arena.select("platforms")
    arena.initialize_episode(physics, np.random.RandomState(0))
    ids = physics.bind(arena.boxes).element_id
    assert len(ids) == 27  # stairs: 3 flights of 9 boxes
    parked = ids[3:]
    np.testing.assert_array_equal(physics.model.geom_pos[parked, 1], course.PARK_Y_M)
    assert np.all(physics.model.geom_rbound[parked] < 0.1)
    np.testing.assert_allclose(physics.model.geom_aabb[parked, 3:], course.PARK_HALF_SIZE_M)


def test_switching_back_restores_the_compiled_bounds():
    arena = make_arena()  # compiled as its first terrain: platforms at 0.02, 0.05, 0.07 m
    physics = compile_arena(arena)
    compiled = {k: getattr(physics.model, k).copy()
                for k in ("geom_size", "geom_pos", "geom_rbound", "geom_aabb", "bvh_aabb")}
    for terrain in ("stairs", "heightfield", "hurdles", "platforms"):
        arena.select(terrain)
        arena.initialize_episode(physics, np.random.RandomState(0))
    for key, value in compiled.items():
        np.testing.assert_allclose(getattr(physics.model, key), value, rtol=1e-12, atol=1e-15,
                                   err_msg=key)


def terrain_sequence(seed, n=24):
    arena = make_arena()
    rs = np.random.RandomState(seed)
    sequence = []
    for _ in range(n):
        arena.prepare_episode(rs)
        heights = (arena.box_tops_m if arena.current_terrain != "heightfield"
                   else arena.sample_heights_m)
        sequence.append((arena.current_terrain, heights))
    return sequence


def test_same_seed_same_terrain_sequence():
    first, again, other = terrain_sequence(5), terrain_sequence(5), terrain_sequence(6)
    assert [t for t, _ in first] == [t for t, _ in again]
    for (_, a), (_, b) in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert [t for t, _ in first] != [t for t, _ in other]
    assert {t for t, _ in first} == set(TERRAIN_NAMES)


def test_a_curriculum_can_select_every_episode():
    curriculum = Curriculum()
    arena = MixedTerrain(("platforms", "stairs"), selection_fn=curriculum.sample)
    rs = np.random.RandomState(0)
    for _ in range(5):
        arena.prepare_episode(rs)
        assert arena.current_terrain in ("platforms", "stairs")
        assert curriculum.level_of(arena.current_height_m) == 1


HURDLES_X_M = [(1.5, 1.56), (3.5, 3.56), (5.5, 5.56), (7.5, 7.56), (9.5, 9.56), (11.5, 11.56),
               (13.5, 13.56), (15.5, 15.56)]


def box_heights_from_model(physics, boxes, x_m, y_m):
    """Ground height under each point from the box geoms in the compiled model."""
    bound = physics.bind(boxes)
    size, pos = np.array(bound.size), np.array(bound.pos)
    on = ((np.abs(x_m[:, None] - pos[None, :, 0]) < size[None, :, 0])
          & (np.abs(y_m[:, None]) <= size[None, :, 1]))
    return np.max(np.where(on, (pos[:, 2] + size[:, 2])[None], 0.0), axis=1, initial=0.0)


@pytest.mark.parametrize("single,config,kwarg,intervals,draw", [
    (Platforms, PlatformsConfig(rises_m=(0.03, 0.04)), "platforms", [(1.5, 3.5), (5.5, 7.5)],
     lambda rs: np.array([0.03, 0.04])),
    (Hurdles, HurdlesConfig(n_hurdles=5), "hurdles", HURDLES_X_M[:5],
     lambda rs: rs.uniform(0.03, 0.06, 5)),
    (Hurdles, HurdlesConfig(height_m=0.05), "hurdles", HURDLES_X_M, lambda rs: np.full(8, 0.05)),
    (Stairs, StairsConfig(), "stairs", [(1.5, 4.9), (6.9, 10.3), (12.3, 15.700000000000001)],
     lambda rs: np.outer(rs.uniform(0.03, 0.07, 3), [1, 2, 3, 4, 5, 4, 3, 2, 1]).ravel()),
    (Stairs, StairsConfig(n_steps=3, gap_m=1.0), "stairs",
     [(1.5, 3.7), (4.7, 6.9), (7.9, 10.100000000000001)],
     lambda rs: np.outer(rs.uniform(0.03, 0.07, 3), [1, 2, 3, 2, 1]).ravel()),
    (Heightfield, HeightfieldConfig(samples_per_cell=1), "heightfield", [(1.5, 7.4)],
     lambda rs: rs.uniform(0.0, 0.05, (40, 60))),
    (Heightfield, HeightfieldConfig(), "heightfield", [(1.5, 7.45)],
     lambda rs: np.kron(rs.uniform(0.0, 0.05, (40, 60)), np.ones((2, 2)))),
])
def test_layouts_and_draws_match_the_single_terrain_arenas(single, config, kwarg, intervals,
                                                           draw):
    """Both arenas draw the terrain frozen here (intervals and draws as the single-terrain
    arenas had them before their layouts moved to ``layouts``) from the same stream, and
    their height queries agree with each other and with the geoms of the compiled model."""
    arena = single(config)
    mixed_arena = MixedTerrain((kwarg,), **{kwarg: config})
    physics = compile_arena(arena)
    rng = np.random.default_rng(0)
    x, y = rng.uniform(-0.5, 17.0, 2000), rng.uniform(-12.0, 12.0, 2000)
    for seed in (1, 2):
        arena.prepare_episode(np.random.RandomState(seed))
        mixed_arena.prepare_episode(np.random.RandomState(seed))
        expected = draw(np.random.RandomState(seed))
        for a in (arena, mixed_arena):
            assert a.obstacle_intervals_x() == intervals
            assert a.course_end_x_m == intervals[-1][1]
            drawn = a.sample_heights_m if kwarg == "heightfield" else a.box_tops_m
            np.testing.assert_array_equal(drawn, expected)
        heights = arena.terrain_height(x, y)
        np.testing.assert_array_equal(mixed_arena.terrain_height(x, y), heights)
        arena.initialize_episode(physics, np.random.RandomState(seed + 10))  # writes prepared
        if kwarg == "heightfield":
            hfield = physics.bind(arena.hfield)
            data = physics.model.hfield_data[hfield.adr:hfield.adr + expected.size]
            np.testing.assert_allclose(data * config.elevation_m, expected.ravel(), rtol=1e-6)
            centre_x = physics.bind(arena.heightfield_geom).pos[0]
            edges_x = centre_x + np.array([-1, 1]) * hfield.size[0]
            np.testing.assert_allclose(edges_x, intervals[0], rtol=1e-15)
        else:
            np.testing.assert_array_equal(box_heights_from_model(physics, arena.boxes, x, y),
                                          heights)
        if kwarg == "stairs":
            rises = np.random.RandomState(seed).uniform(0.03, 0.07, 3)
            np.testing.assert_allclose(arena.flight_rises_m(), rises, rtol=1e-15)
            np.testing.assert_array_equal(
                stairs_flight_rises_m(config, mixed_arena.box_tops_m), arena.flight_rises_m())


def test_heightfield_only_arena():
    arena = make_arena(("heightfield",))
    physics = compile_arena(arena)
    assert arena.boxes == []
    arena.initialize_episode(physics, np.random.RandomState(0))
    check_rays(arena, physics, np.random.default_rng(0))


@pytest.mark.parametrize("make,error,match", [
    (lambda: MixedTerrain(("platforms", "ramps")), ValueError,
     "unknown terrain.*'ramps'.*valid terrains: platforms, hurdles, heightfield, stairs"),
    (lambda: MixedTerrain(()), ValueError, "at least one of: platforms, hurdles"),
    (lambda: MixedTerrain(("stairs", "stairs")), ValueError, "repeat"),
    (lambda: MixedTerrain(("stairs",), stairs=HurdlesConfig()), TypeError, "StairsConfig"),
    (lambda: MixedTerrain(selection_fn=3), TypeError, "selection_fn"),
    (lambda: MixedTerrain(platforms=PlatformsConfig(rises_m=(0.05,) * 12)), ValueError,
     "platforms course ends .* beyond the ground"),
    (lambda: MixedTerrain(("stairs",)).select("hurdles", 0.05), ValueError,
     "'hurdles' is not enabled; enabled terrains: stairs"),
    (lambda: MixedTerrain().select("ramps"), ValueError, "unknown terrain"),
    (lambda: MixedTerrain().select("stairs", -0.01), ValueError,
     r"height_m for stairs must be None .* or > 0 m"),
    (lambda: MixedTerrain().select("platforms", float("nan")), ValueError, "> 0 m"),
    (lambda: MixedTerrain().select("heightfield", 0.2), ValueError,
     r"in \[0, elevation_m = 0.1\] m"),
    (lambda: MixedTerrain(selection_fn=lambda rs: ("stairs", 0.0)).prepare_episode(
        np.random.RandomState(0)), ValueError, "height_m for stairs"),
    (lambda: MixedTerrain(selection_fn=lambda rs: "stairs").prepare_episode(
        np.random.RandomState(0)), ValueError, "must return"),
])
def test_bad_arguments_raise(make, error, match):
    with pytest.raises(error, match=match):
        make()
