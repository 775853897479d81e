"""The #8 targets read from an evaluation: every one found in the shipped manifest, the bounds'
directions, and the replacement rule (targets the incumbent meets that a candidate loses)."""

import copy
import json

import pytest

from agents.evaluation.targets import (
    DYNAMICS_TARGETS,
    TARGETS,
    evaluation_of,
    lost_targets,
    render,
    targets_met,
)

SHIPPED_MANIFEST = "agents/pretrained/trot/manifest.json"


@pytest.fixture(scope="module")
def shipped():
    with open(SHIPPED_MANIFEST) as f:
        return evaluation_of(json.load(f))


def test_every_target_reads_a_number_from_the_shipped_evaluation(shipped):
    assert len(TARGETS) == 18
    assert all(t.value(shipped) is not None for t in TARGETS)
    assert TARGETS[0].value(shipped) == shipped["gait_tracking"]["metrics"]["2.0Hz"]["hamming"]


def test_bounds_and_the_replacement_rule(shipped):
    candidate = copy.deepcopy(shipped)
    metrics = candidate["velocity_tracking"]["metrics"]["2.0Hz_0.6mps"]
    metrics["rmse_mps"] = 0.1  # at the bound: met (<=)
    assert lost_targets(candidate, shipped) == []
    metrics["rmse_mps"] = 0.11
    frequencies = candidate["gait_tracking"]["metrics"]["1.5Hz"]["gait_frequency_hz_per_foot"]
    frequencies[2] = 1.46  # 2.7 % off: within 3 %
    assert lost_targets(candidate, shipped) == ["flat 2.0 Hz / 0.6 m/s forward-velocity RMSE"]
    frequencies[2] = 1.45  # 3.3 % off
    assert lost_targets(candidate, shipped) == ["flat 2.0 Hz / 0.6 m/s forward-velocity RMSE",
                                                "stance frequency error at 1.5 Hz (worst foot)"]
    del candidate["noise"]  # a candidate that cannot show a target loses it
    assert "10x sensor noise: Hamming similarity" in lost_targets(candidate, shipped)
    table = render(candidate, against=shipped)
    assert "0.11 (missed)" in table and table.count("\n|") == len(TARGETS) + 1


def test_a_manifest_without_an_evaluation_is_refused():
    with pytest.raises(ValueError, match="no evaluation"):
        evaluation_of({"evaluation": None})


def test_targets_met_counts_only_what_the_experiments_show(shipped):
    """A held-out selection runs some experiments: the targets of the others are left out."""
    partial = {name: shipped[name] for name in ("robustness", "terrain_limits")}
    met = targets_met(partial)
    assert list(met) == [t.name for t in TARGETS
                         if t.name.startswith(("success with thrown", "largest"))]
    assert len(met) == 7
    assert met == {name: ok for name, ok in targets_met(shipped).items() if name in met}
    lowered = copy.deepcopy(partial)
    lowered["terrain_limits"]["metrics"]["heightfield"]["limit_m"] = 0.075
    assert targets_met(lowered)["largest heightfield height crossed"] is False


def test_a_success_rate_shows_its_interval_and_a_miss_within_it(shipped):
    """19 of 20 against a 100 % bound: missed, but 100 % lies in its 95 % interval; 13 of 20
    against 100 % is a real miss."""
    candidate = copy.deepcopy(shipped)
    hurdles = candidate["robustness"]["metrics"]["hurdles"]
    hurdles["success_rate"], hurdles["success_interval"] = 0.95, [0.763869, 0.991119]
    target = next(t for t in TARGETS if t.name == "success with thrown objects: hurdles")
    assert target.interval(candidate) == (0.763869, 0.991119)
    assert target.interval({}) is None
    assert "0.95 [0.76, 0.99] (missed)" in render(candidate)  # 1.0 is above the interval
    hurdles["success_interval"] = [0.7639, 1.0]
    assert "(missed; the bound is within the 95 % interval)" in render(candidate)
    assert TARGETS[0].interval(candidate) is None  # not a rate


def test_the_dynamics_bounds_read_the_worst_case():
    """Two cases: the worse of each number decides, excursions of flat ground and courses
    alike, and a course-less case's None is skipped."""
    case = {"hamming": 0.95, "velocity_rmse_mps": 0.05, "course_fall_rate": 0.0,
            "q_violation_rad": 0.001, "course_q_violation_rad": 0.004}
    metrics = {"dynamics": {"metrics": {
        "nominal": case, "kp_1.2x": {**case, "hamming": 0.87, "course_q_violation_rad": None,
                                     "course_fall_rate": None}}}}
    values = [t.value(metrics) for t in DYNAMICS_TARGETS]
    assert values == [0.87, 0.05, 0.0, 0.004]
    assert [t.met(metrics) for t in DYNAMICS_TARGETS] == [False, True, True, True]
