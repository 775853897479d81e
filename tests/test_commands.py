"""Tests of loco_suite.tasks.commands."""

import math

import numpy as np
import pytest

from loco_suite.tasks.commands import (
    STEERING_TIME_CONSTANT_S,
    VALID_GAITS,
    Command,
    ConstantCommand,
    SampledCommand,
    ScheduledCommand,
    obstacle_slowdown_schedule,
    steering_displacement,
    to_yaw_frame,
)

DT = 0.025


def target_displacement_world(base_xy, command, control_dt_s,
                              time_constant_s=STEERING_TIME_CONSTANT_S):
    """A command's target displacement, world frame: `steering_displacement` of its numbers."""
    return steering_displacement(base_xy, command.speed_mps, command.lateral_target_m,
                                 control_dt_s, time_constant_s)


def target_displacement(base_xy, yaw_rad, command, control_dt_s):
    """The same in the frame rotated by yaw_rad (observation slice 74:76)."""
    return to_yaw_frame(target_displacement_world(base_xy, command, control_dt_s), yaw_rad)


def test_command_defaults_and_positional():
    c = Command()
    assert (c.frequency_hz, c.speed_mps, c.gait, c.duty_factor) == (2.0, 0.6, "trot", 0.5)
    fast = Command(3.0, 0.8)
    assert fast.frequency_hz == 3.0 and fast.speed_mps == 0.8
    assert "pronk" in VALID_GAITS


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"frequency_hz": 0.0}, "frequency_hz"),
        ({"frequency_hz": 5.5}, "frequency_hz"),
        ({"frequency_hz": math.nan}, "frequency_hz"),
        ({"speed_mps": -0.1}, "speed_mps"),
        ({"speed_mps": math.inf}, "speed_mps"),
        ({"speed_mps": 1.6}, "speed_mps"),
        ({"duty_factor": 1.0}, "duty_factor"),
        ({"duty_factor": 0.0}, "duty_factor"),
        ({"gait": "gallop"}, "trot"),
        ({"lateral_target_m": math.nan}, "lateral_target_m"),
    ],
)
def test_command_validation(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Command(**kwargs)


def test_command_bounds_inclusive():
    Command(frequency_hz=5.0, speed_mps=1.5)
    Command(speed_mps=0.0)


def test_constant_command():
    src = ConstantCommand(Command(2.5, 0.7))
    src.reset(np.random.default_rng(0))
    assert src(0.0, [0.0, 0.0]) == Command(2.5, 0.7)
    assert src(10.0, [5.0, 1.0]) == Command(2.5, 0.7)


def test_sampled_command_ranges_and_hold():
    src = SampledCommand()
    rng = np.random.default_rng(0)
    seen = []
    for _ in range(200):
        src.reset(rng)
        c = src(0.0, [0.0, 0.0])
        assert src(3.0, [1.0, 0.0]) is c
        assert 1.5 <= c.frequency_hz <= 2.5 and 0.4 <= c.speed_mps <= 0.8
        assert c.duty_factor == 0.5 and c.gait == "trot"
        seen.append(c.speed_mps)
    assert min(seen) < 0.45 and max(seen) > 0.75


def test_sampled_command_reproducible_and_errors():
    a, b = SampledCommand(), SampledCommand()
    a.reset(np.random.default_rng(7))
    b.reset(np.random.default_rng(7))
    assert a(0.0, [0, 0]) == b(0.0, [0, 0])
    with pytest.raises(RuntimeError):
        SampledCommand()(0.0, [0.0, 0.0])
    with pytest.raises(ValueError):
        SampledCommand(frequency_range_hz=(2.5, 1.5))
    with pytest.raises(ValueError):
        SampledCommand(speed_range_mps=(0.4, 2.0))


def test_obstacle_schedule_values():
    fn = obstacle_slowdown_schedule([(2.0, 3.0)])

    def at(x):
        return fn(0.0, np.array([x, 0.0]))

    assert at(0.0) == Command(3.0, 0.8)
    assert at(1.5) == Command(3.0, 0.8)
    mid = at(1.75)  # halfway down the ramp
    assert mid.frequency_hz == pytest.approx(2.5) and mid.speed_mps == pytest.approx(0.6)
    assert at(2.0) == Command(2.0, 0.4)
    assert at(2.5) == Command(2.0, 0.4)
    after = at(3.125)
    assert after.speed_mps == pytest.approx(0.5) and after.frequency_hz == pytest.approx(2.25)
    assert at(3.5) == Command(3.0, 0.8)
    src = ScheduledCommand(fn)
    src.reset(np.random.default_rng(0))
    assert src(1.0, [2.5, 0.3]) == Command(2.0, 0.4)


def test_obstacle_schedule_overlap_step_and_errors():
    fn = obstacle_slowdown_schedule([(1.0, 1.2), (1.6, 2.0)])
    # Gaps 0.25 m and 0.15 m: blends 0.5 and 0.7; the slower (0.7) wins.
    assert fn(0.0, [1.45, 0.0]).speed_mps == pytest.approx(0.8 - 0.7 * 0.4)
    step = obstacle_slowdown_schedule([(1.0, 2.0)], ramp_m=0.0)
    assert step(0.0, [0.999, 0.0]) == Command(3.0, 0.8)
    assert step(0.0, [1.0, 0.0]) == Command(2.0, 0.4)
    assert obstacle_slowdown_schedule([])(0.0, [1.0, 0.0]) == Command(3.0, 0.8)
    walk = obstacle_slowdown_schedule([(1.0, 2.0)], slow=Command(1.0, 0.3, gait="walk"))
    assert walk(0.0, [0.7, 0.0]).gait == "trot" and walk(0.0, [0.8, 0.0]).gait == "walk"
    with pytest.raises(ValueError):
        obstacle_slowdown_schedule([(2.0, 1.0)])
    with pytest.raises(ValueError):
        obstacle_slowdown_schedule([(1.0, 2.0)], ramp_m=-1.0)


def test_target_displacement_world_authors_one_step_law():
    """time_constant_s = one control step: the whole offset in one step, clipped at dx / 2."""
    c = Command(speed_mps=0.6)
    assert target_displacement_world([3.0, 0.0], c, DT, DT) == pytest.approx([0.015, 0.0])
    np.testing.assert_allclose(target_displacement_world([0.0, 0.004], c, DT, DT),
                               [0.015, -0.004])
    np.testing.assert_allclose(target_displacement_world([0.0, -1.0], c, DT, DT), [0.015, 0.0075])
    shifted = Command(speed_mps=0.6, lateral_target_m=0.5)
    np.testing.assert_allclose(target_displacement_world([0.0, 0.498], shifted, DT, DT),
                               [0.015, 0.002])
    batch = target_displacement_world(np.array([[0.0, 0.0], [0.0, 1.0]]), c, DT, DT)
    np.testing.assert_allclose(batch, [[0.015, 0.0], [0.015, -0.0075]])


def test_target_displacement_world_default_steers_with_half_second_time_constant():
    """0.5 s: a 4 cm offset asks for 4 cm x 0.025 / 0.5 = 2 mm per step (3.8 deg), not the
    clipped 7.5 mm (26.6 deg); an offset followed exactly decays about as exp(-t / 0.5 s)."""
    assert STEERING_TIME_CONSTANT_S == 0.5
    c = Command(speed_mps=0.6)
    np.testing.assert_allclose(target_displacement_world([0.0, 0.04], c, DT), [0.015, -0.002])
    np.testing.assert_allclose(target_displacement_world([0.0, -1.0], c, DT), [0.015, 0.0075])
    y = 0.04
    for _ in range(20):  # 0.5 s of steps that move exactly as the target asks
        y += target_displacement_world([0.0, y], c, DT)[1]
    assert y == pytest.approx(0.04 * (1.0 - DT / 0.5) ** 20)
    assert y == pytest.approx(0.04 * math.exp(-1.0), rel=0.03)
    for bad in (0.0, -1.0, math.inf, math.nan):
        with pytest.raises(ValueError, match="time_constant_s"):
            target_displacement_world([0.0, 0.0], c, DT, bad)


def test_target_displacement_local_frame():
    c = Command(speed_mps=0.6)
    np.testing.assert_allclose(target_displacement([0.0, 0.0], 0.0, c, DT), [0.015, 0.0])
    np.testing.assert_allclose(
        target_displacement([0.0, 0.0], math.pi / 2, c, DT), [0.0, -0.015], atol=1e-15
    )
    batch = target_displacement(np.zeros((2, 2)), np.array([0.0, math.pi]), c, DT)
    np.testing.assert_allclose(batch, [[0.015, 0.0], [-0.015, 0.0]], atol=1e-15)
