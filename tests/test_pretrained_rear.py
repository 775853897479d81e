"""The shipped rear-heightmap policy (agents/pretrained/trot_rear): it takes the paper's 268
floats and the under-body grid's 112 (`rear_heightmap="body"`), and it crosses the target's
11 cm hurdles, where the paper-faithful policy's rear feet stall (~1.9 s behind the front ones
at 7.5 cm, 0 of 20 courses: docs/experiments/2026-12-20-rear-heightmap.md) and the 8 x 8 rear
grid's policy caught a front foot behind a bar (3 of 10 held-out courses at 9 cm:
docs/experiments/2026-12-21-body-grid.md)."""

import json

import pytest

pytest.importorskip("torch")

from agents.evaluation.episode_batch import run_episode  # noqa: E402
from agents.evaluation.metrics import front_foot_trapped, rear_lag_s, success  # noqa: E402
from agents.evaluation.rollout import EpisodeSpec, load_policy  # noqa: E402

REAR = "agents/pretrained/trot_rear"


def test_the_rear_policy_observes_the_body_grid_and_its_manifest_records_it():
    policy = load_policy(REAR)
    assert policy.rear_heightmap == "body" and policy.input_size == 268 + 112
    with open(f"{REAR}/manifest.json") as f:
        manifest = json.load(f)
    assert manifest["config"]["task_kwargs"]["rear_heightmap"] == "body"
    assert manifest["evaluation"]["terrain_limits"]["metrics"]["hurdles"]["limit_m"] >= 0.11


def test_it_finishes_the_11_cm_hurdle_course():
    """Seed 0 of the terrain-limits protocol at 11 cm (eight bars, 2.0 Hz, 0.6 m/s, 1.25x
    time slack): the rear policy finishes, no front foot caught, its rear feet on average
    under 1.6 s behind the front ones at each bar (seed 0: 1.44 s; 20 seeds at 12 cm: 1.62)."""
    trace = run_episode(EpisodeSpec(task="hurdles_trot", height_m=0.11, seed=0),
                        load_policy(REAR))
    assert trace.spec.rear_heightmap == "body" and success(trace)
    assert not front_foot_trapped(trace)
    assert rear_lag_s(trace) < 1.6
