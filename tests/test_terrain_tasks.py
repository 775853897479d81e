"""Terrain tasks: registration, fixed heights, the heightmap over obstacles, the curriculum."""

import numpy as np
import pytest

import loco_suite
from loco_suite.tasks import observations as keys

TERRAIN_TASKS = ("platforms_trot", "hurdles_trot", "heightfield_trot", "stairs_trot",
                 "curriculum_trot", "mixed_trot")


def teleport(env, x_m):
    """Puts the walker at x with its feet on the terrain and refreshes the observation."""
    task = env.task
    z = float(task.arena.terrain_height(x_m, 0.0)) + 0.27
    task.walker.set_pose(env.physics, position=(x_m, 0.0, z), quaternion=(1, 0, 0, 0))
    env.physics.forward()


@pytest.mark.parametrize("task", TERRAIN_TASKS)
def test_terrain_task_runs(task):
    assert ("a1", task) in loco_suite.ALL_TASKS
    env = loco_suite.load("a1", task, seed=0)
    timestep = env.reset()
    for _ in range(20):
        timestep = env.step(np.zeros(12))
    assert all(np.isfinite(v).all() for v in timestep.observation.values())


def test_stairs_at_fixed_height_seen_by_the_heightmap():
    env = loco_suite.load("a1", "stairs_trot", seed=0, height=0.09, noise_scale=0.0)
    env.reset()
    teleport(env, 1.2)  # first step at x = 1.5 m; the grid spans x + 0.205 .. x + 0.535
    walker, physics = env.task.walker, env.physics
    heights = walker.scanner.scan(physics.model.ptr, physics.data.ptr,
                                  walker.base_position(physics), 0.0).reshape(16, 12)
    np.testing.assert_allclose(heights[:, 0], 0.27, atol=1e-3)  # before the step
    assert np.isclose(heights[:, -1], 0.27 - 0.09, atol=1e-3).all()  # on the first tread
    assert env.task.arena.terrain_height(1.6, 0.0) == pytest.approx(0.09)


def test_fixed_height_applies_to_every_terrain():
    for task, probe_x in (("platforms_trot", 2.0), ("hurdles_trot", 1.53)):
        env = loco_suite.load("a1", task, seed=0, height=0.11)
        env.reset()
        assert env.task.arena.terrain_height(probe_x, 0.0) == pytest.approx(0.11)


def test_bad_terrain_arguments():
    with pytest.raises(ValueError, match="height"):
        loco_suite.load("a1", "stairs_trot", height=-0.05)
    with pytest.raises(TypeError, match="StairsConfig"):
        loco_suite.load("a1", "stairs_trot", terrain_config=object())


def test_curriculum_levels_up_after_a_crossing_and_shares_state():
    env = loco_suite.load("a1", "curriculum_trot", seed=3)
    task = env.task
    env.reset()
    while task._start_on_top:  # an episode that starts on the ground
        env.reset()
    task.pop_episode_reports()
    assert task.curriculum.level == 1
    env.step(np.zeros(12))
    end_of_obstacle = task.arena.obstacle_intervals_x()[0][1]
    teleport(env, end_of_obstacle + 0.5)
    env.step(np.zeros(12))
    terrain = task.arena.current_terrain
    env.reset()  # reports the finished episode
    assert task.pop_episode_reports() == [(True, 1, terrain, True)]
    assert task.curriculum.level == 2
    task.set_curriculum_state({"level": 3, "episodes": 10, "crossings": 2})
    levels = set()
    for _ in range(60):  # P(a level never drawn) < 1e-3
        env.reset()
        levels.add(task.episode_level)
        assert task.arena.current_height_m in (0.02, 0.05, 0.07)
    assert levels == {1, 2, 3}
    assert task.curriculum.log_dict()["curriculum/level"] == 3.0


def test_mixed_trot_visits_every_terrain_without_recompiling():
    env = loco_suite.load("a1", "mixed_trot", seed=0)
    env.reset()
    physics = env.physics
    seen = set()
    for _ in range(16):
        env.reset()
        seen.add(env.task.arena.current_terrain)
        assert env.physics is physics
    assert seen == {"platforms", "hurdles", "heightfield", "stairs"}
    assert env.reset().observation[keys.HEIGHTMAP].shape == (192,)


def test_curriculum_terrains_can_be_overridden_from_json_like_mappings():
    four = ("platforms", "stairs", "hurdles", "heightfield")
    env = loco_suite.load("a1", "curriculum_trot", seed=1, curriculum={"terrains": four})
    assert env.task.curriculum.config.terrains == four
    assert env.task.curriculum.config.levels_m == (0.02, 0.05, 0.07)  # the rest stays the paper's
    seen = set()
    for _ in range(24):
        env.reset()
        seen.add(env.task.arena.current_terrain)
    assert seen == set(four)
    with pytest.raises(TypeError, match="valid: .*terrains"):
        loco_suite.load("a1", "curriculum_trot", curriculum={"terain": four})
    with pytest.raises(ValueError, match="valid terrains"):
        loco_suite.load("a1", "curriculum_trot", curriculum={"terrains": ("lava",)})


def test_curriculum_heights_are_checked_against_every_terrain_when_built():
    four = ("platforms", "stairs", "hurdles", "heightfield")
    curriculum = {"terrains": four, "levels_m": (0.02, 0.11)}
    with pytest.raises(ValueError, match=r"heightfield must be .* elevation_m = 0.1\] m"):
        loco_suite.load("a1", "curriculum_trot", curriculum=curriculum)
    env = loco_suite.load("a1", "curriculum_trot", curriculum=curriculum, seed=0,
                          terrain_configs={"heightfield": {"elevation_m": 0.12}})
    task = env.task
    task.set_curriculum_state({"level": 2, "episodes": 0, "crossings": 0})
    heights = set()
    for _ in range(40):
        env.reset()
        if task.arena.current_terrain == "heightfield":
            heights.add(task.arena.current_height_m)
    assert heights == {0.02, 0.11}
    with pytest.raises(ValueError, match="not among the curriculum's terrains"):
        loco_suite.load("a1", "curriculum_trot", terrain_configs={"hurdles": {}})


def test_obstacles_to_cross_sets_what_counts_as_a_crossing():
    env = loco_suite.load("a1", "curriculum_trot", seed=4,
                          curriculum={"obstacles_to_cross": 2, "start_on_platform_prob": 0.0})
    task = env.task
    outcomes = []
    for past in (0, 1):  # past the end of the first obstacle, then of the second
        env.reset()
        task.pop_episode_reports()
        intervals = task.arena.obstacle_intervals_x()
        assert len(intervals) >= 2
        env.step(np.zeros(12))
        teleport(env, intervals[past][1] + 0.3)
        env.step(np.zeros(12))
        env.reset()
        outcomes.append(task.pop_episode_reports()[0][0])
    assert outcomes == [False, True]
    with pytest.raises(ValueError, match="obstacles_to_cross must be an integer >= 1"):
        loco_suite.load("a1", "curriculum_trot", curriculum={"obstacles_to_cross": 0})


def test_obstacles_to_cross_per_terrain_counts_on_the_episodes_terrain():
    env = loco_suite.load("a1", "curriculum_trot", seed=4,
                          curriculum={"terrains": ["stairs", "hurdles"],
                                      "obstacles_to_cross": [1, 3]})
    task = env.task
    outcomes = {}
    for _ in range(20):  # past the end of the second obstacle, until both terrains came up
        if len(outcomes) == 2:
            break
        env.reset()
        task.pop_episode_reports()
        terrain = task.arena.current_terrain
        env.step(np.zeros(12))
        teleport(env, task.arena.obstacle_intervals_x()[1][1] + 0.3)
        env.step(np.zeros(12))
        env.reset()
        outcomes.setdefault(terrain, task.pop_episode_reports()[0][0])
    assert outcomes == {"stairs": True, "hurdles": False}
