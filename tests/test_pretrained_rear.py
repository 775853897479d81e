"""The shipped rear-heightmap policy (agents/pretrained/trot_rear): it takes the paper's 268
floats and the rear grid's 64, and it crosses 7.5 cm hurdles, where the paper-faithful
policy's rear feet stall (session 24: ~1.9 s behind the front ones, 0 of 20 courses)."""

import json

import pytest

pytest.importorskip("torch")

from agents.evaluation.metrics import rear_lag_s, success  # noqa: E402
from agents.evaluation.rollout import EpisodeSpec, load_policy, run_episode  # noqa: E402

REAR = "agents/pretrained/trot_rear"


def test_the_rear_policy_observes_the_rear_grid_and_its_manifest_records_it():
    policy = load_policy(REAR)
    assert policy.observes_rear_heightmap and policy.input_size == 268 + 64
    with open(f"{REAR}/manifest.json") as f:
        manifest = json.load(f)
    assert manifest["config"]["task_kwargs"]["rear_heightmap"] is True
    assert manifest["evaluation"]["terrain_limits"]["metrics"]["hurdles"]["limit_m"] >= 0.075


def test_it_finishes_the_75_mm_hurdle_course():
    """Seed 0 of the terrain-limits protocol at 7.5 cm (eight bars, 2.0 Hz, 0.6 m/s, 1.25x
    time slack): the rear policy finishes (the paper-faithful policy: 0 of 20 seeds), its rear
    feet on average under 1.8 s behind the front ones at each bar (the other's: ~1.9 s)."""
    trace = run_episode(EpisodeSpec(task="hurdles_trot", height_m=0.075, seed=0),
                        load_policy(REAR))
    assert trace.spec.rear_heightmap and success(trace)
    assert rear_lag_s(trace) < 1.8
