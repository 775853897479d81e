"""The fixed-order terrain curriculum."""

import numpy as np
import pytest

from loco_suite.tasks.curriculum import (
    Curriculum,
    CurriculumConfig,
    crossed_obstacle,
    level_weights,
)

N_SAMPLES = 20000


def test_starts_at_level_one_with_paper_defaults():
    curriculum = Curriculum()
    assert curriculum.level == 1
    assert curriculum.max_level == 3
    assert curriculum.config.levels_m == (0.02, 0.05, 0.07)
    rng = np.random.default_rng(0)
    samples = [curriculum.sample(rng) for _ in range(200)]
    assert {height for _, height in samples} == {0.02}
    assert {terrain for terrain, _ in samples} == {"platforms", "stairs"}


@pytest.mark.parametrize("rng", [np.random.default_rng(1), np.random.RandomState(1)])
def test_level_frequencies_follow_k_plus_one_squared(rng):
    curriculum = Curriculum()
    curriculum.load_state_dict({"level": 3, "episodes": 0, "crossings": 0})
    heights = np.array([curriculum.sample(rng)[1] for _ in range(N_SAMPLES)])
    freq = np.array([np.mean(np.isclose(heights, h)) for h in (0.02, 0.05, 0.07)])
    expected = np.array([4.0, 9.0, 16.0]) / 29.0
    np.testing.assert_allclose(freq, expected, atol=0.015)
    np.testing.assert_allclose(level_weights(3), expected)
    np.testing.assert_allclose(level_weights(2), [4 / 13, 9 / 13])


def test_start_on_obstacle_frequency():
    curriculum = Curriculum()
    rng = np.random.default_rng(2)
    share = np.mean([curriculum.sample_start_on_obstacle(rng) for _ in range(N_SAMPLES)])
    assert share == pytest.approx(0.4, abs=0.015)


def test_level_up_only_after_crossing_at_current_level():
    curriculum = Curriculum()
    assert not curriculum.report_episode(False, at_level=1)
    assert curriculum.level == 1
    assert curriculum.report_episode(True, at_level=1)
    assert curriculum.level == 2
    assert not curriculum.report_episode(True, at_level=1)  # a stale, easier episode
    assert curriculum.level == 2
    assert curriculum.report_episode(True, at_level=curriculum.level_of(0.05))
    assert curriculum.report_episode(True, at_level=3) is False  # already at the top
    assert curriculum.level == 3
    assert curriculum.log_dict() == {
        "curriculum/level": 3.0, "curriculum/max_height_m": 0.07,
        "curriculum/episodes": 5.0, "curriculum/crossings": 3.0,
    }


def test_state_dict_round_trip():
    curriculum = Curriculum()
    curriculum.report_episode(True, at_level=1)
    curriculum.report_episode(False, at_level=2)
    restored = Curriculum()
    restored.load_state_dict(curriculum.state_dict())
    assert restored.state_dict() == curriculum.state_dict() == {
        "level": 2, "episodes": 2, "crossings": 1}
    assert restored.log_dict() == curriculum.log_dict()
    with pytest.raises(ValueError, match=r"level must be in \[1, 3\]"):
        restored.load_state_dict({"level": 4, "episodes": 0, "crossings": 0})


def test_crossed_obstacle():
    interval = (1.5, 3.5)
    assert crossed_obstacle([0.0, 1.0, 2.5, 3.6], interval)
    assert not crossed_obstacle([0.0, 2.5, 3.4], interval)  # still on top
    assert not crossed_obstacle([2.0, 4.0], interval)  # started on top
    assert not crossed_obstacle(np.array([0.0, 4.0, 3.0]), interval)  # came back
    with pytest.raises(ValueError, match="start < end"):
        crossed_obstacle([0.0], (2.0, 1.0))
    with pytest.raises(ValueError, match="at least one"):
        crossed_obstacle([], interval)


@pytest.mark.parametrize("kwargs,match", [
    ({"levels_m": ()}, "non-empty"),
    ({"levels_m": (0.05, 0.02)}, "increasing"),
    ({"levels_m": (-0.01, 0.02)}, "> 0"),
    ({"terrains": ()}, "at least one"),
    ({"start_on_platform_prob": 1.5}, r"\[0, 1\]"),
])
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CurriculumConfig(**kwargs)


def test_level_of_unknown_height_raises():
    with pytest.raises(ValueError, match="not a level height"):
        Curriculum().level_of(0.03)


FOUR = ("platforms", "stairs", "hurdles", "heightfield")


def test_terrain_weights_set_terrain_frequencies():
    curriculum = Curriculum(CurriculumConfig(terrains=FOUR, terrain_weights=(1.0, 2.0, 1.0, 1.0)))
    rng = np.random.default_rng(4)
    terrains = [curriculum.sample(rng)[0] for _ in range(N_SAMPLES)]
    freq = [terrains.count(name) / N_SAMPLES for name in FOUR]
    np.testing.assert_allclose(freq, [0.2, 0.4, 0.2, 0.2], atol=0.015)


def test_per_terrain_levels_rise_independently():
    curriculum = Curriculum(CurriculumConfig(terrains=FOUR, per_terrain=True,
                                             levels_m=(0.02, 0.05, 0.07, 0.09)))
    assert curriculum.report_episode(True, at_level=1, terrain="stairs")
    assert curriculum.report_episode(True, at_level=2, terrain="stairs")
    assert not curriculum.report_episode(True, at_level=2, terrain="hurdles")  # hurdles at 1
    assert [curriculum.terrain_level(t) for t in FOUR] == [1, 3, 1, 1]
    assert curriculum.level == 3
    rng = np.random.default_rng(5)
    heights = {t: set() for t in FOUR}
    for _ in range(4000):
        terrain, height = curriculum.sample(rng)
        heights[terrain].add(height)
    assert heights["stairs"] == {0.02, 0.05, 0.07}
    assert heights["platforms"] == heights["hurdles"] == heights["heightfield"] == {0.02}
    log = curriculum.log_dict()
    assert log["curriculum/level_stairs"] == 3.0 and log["curriculum/level_platforms"] == 1.0
    with pytest.raises(ValueError, match="terrain must be one of"):
        curriculum.report_episode(True, at_level=1)
    with pytest.raises(ValueError, match="need a terrain"):
        curriculum.sample_level(rng)


def test_demotion_after_a_window_of_failed_attempts():
    config = CurriculumConfig(terrains=FOUR, per_terrain=True, demote_window=3, demote_below=0.5)
    curriculum = Curriculum(config)
    curriculum.load_state_dict({"level": 3, "episodes": 0, "crossings": 0})  # a shared state
    assert [curriculum.terrain_level(t) for t in FOUR] == [3, 3, 3, 3]
    curriculum.report_episode(False, at_level=3, terrain="hurdles")
    curriculum.report_episode(False, at_level=2, terrain="hurdles")  # lower level: not counted
    curriculum.report_episode(False, at_level=3, terrain="hurdles", attempted=False)  # on top
    curriculum.report_episode(True, at_level=3, terrain="hurdles")  # top: counts as a crossing
    assert curriculum.terrain_level("hurdles") == 3
    curriculum.report_episode(False, at_level=3, terrain="hurdles")  # 1 of 3 crossed < 0.5
    assert curriculum.terrain_level("hurdles") == 2
    for _ in range(3):
        curriculum.report_episode(True, at_level=3, terrain="stairs")  # 3 of 3: stays
    assert [curriculum.terrain_level(t) for t in FOUR] == [3, 3, 2, 3]
    restored = Curriculum(config)
    restored.load_state_dict(curriculum.state_dict())
    assert restored.state_dict() == curriculum.state_dict()
    assert restored.state_dict()["levels"]["hurdles"] == 2
    with pytest.raises(ValueError, match="do not match"):
        Curriculum(CurriculumConfig(per_terrain=True)).load_state_dict(curriculum.state_dict())


def test_obstacles_to_cross_per_terrain():
    shared = CurriculumConfig(terrains=FOUR, obstacles_to_cross=3)
    assert [shared.obstacles_to_cross_on(t) for t in FOUR] == [3, 3, 3, 3]
    per_terrain = CurriculumConfig(terrains=FOUR, obstacles_to_cross=[2, 1, 4, 1])  # JSON list
    assert [per_terrain.obstacles_to_cross_on(t) for t in FOUR] == [2, 1, 4, 1]
    with pytest.raises(ValueError, match="terrain must be one of"):
        per_terrain.obstacles_to_cross_on("flat")


def test_demotion_stops_at_level_one():
    curriculum = Curriculum(CurriculumConfig(demote_window=2))
    for _ in range(4):
        curriculum.report_episode(False, at_level=1)
    assert curriculum.level == 1


@pytest.mark.parametrize("kwargs,match", [
    ({"terrains": ("stairs", "stairs")}, "must not repeat"),
    ({"terrain_weights": (1.0,)}, "one finite weight > 0 per terrain"),
    ({"terrain_weights": (1.0, 0.0)}, "one finite weight > 0 per terrain"),
    ({"demote_window": -1}, "demote_window must be >= 0"),
    ({"demote_below": 2.0}, r"demote_below must be in \[0, 1\]"),
    ({"obstacles_to_cross": 0}, "obstacles_to_cross must be an integer >= 1"),
    ({"obstacles_to_cross": (2, 3, 4)}, r"one per terrain \('platforms', 'stairs'\)"),
    ({"obstacles_to_cross": 1.5}, "obstacles_to_cross must be an integer >= 1"),
])
def test_bad_extension_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CurriculumConfig(**kwargs)


def test_states_convert_between_shared_and_per_terrain_curricula():
    per_terrain = Curriculum(CurriculumConfig(terrains=FOUR, per_terrain=True))
    per_terrain.load_state_dict({"level": 2, "levels": {"all": 2}, "episodes": 3,
                                 "crossings": 1})  # a shared curriculum with demotion
    assert [per_terrain.terrain_level(t) for t in FOUR] == [2, 2, 2, 2]
    per_terrain.report_episode(True, at_level=2, terrain="hurdles")
    shared = Curriculum(CurriculumConfig(terrains=FOUR))
    shared.load_state_dict(per_terrain.state_dict())
    assert shared.state_dict() == {"level": 3, "episodes": 4, "crossings": 2}
