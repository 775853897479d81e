"""Checkpoint selection on held-out seeds: which checkpoints, the score, resuming, errors."""

import json
import math
import os
import subprocess
import sys

import pytest

pytest.importorskip("torch")

from agents import select  # noqa: E402
from agents.evaluation import EXPERIMENTS  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def test_every_nth_checkpoint_and_the_last():
    assert select.choose_iterations([0, 25, 50, 75, 100, 110], 50, None) == [0, 50, 100, 110]
    assert select.choose_iterations([0, 25, 50], None, [25]) == [25]
    with pytest.raises(ValueError, match=r"iterations \[30\]"):
        select.choose_iterations([0, 25, 50], None, [25, 30])
    with pytest.raises(ValueError, match="no model_"):
        select.choose_iterations([], 50, None)


def test_score_is_the_mean_of_every_success_rate():
    results = {
        "transitions": {"metrics": {"platforms": {"success_rate": 1.0, "hamming": 0.9},
                                    "stairs": {"success_rate": 0.5}}},
        "gait_tracking": {"metrics": {"2.0Hz": {"success_rate": 0.0}, "note": "text"}},
        "terrain_limits": {"metrics": {"hurdles": {"limit_m": 0.06, "success_by_height": {
            "0.075": 0.25, "0.090": 0.0}}}},
    }
    assert select.success_rates(results) == {"transitions/platforms": 1.0,
                                             "transitions/stairs": 0.5,
                                             "gait_tracking/2.0Hz": 0.0,
                                             "terrain_limits/hurdles@0.075": 0.25,
                                             "terrain_limits/hurdles@0.090": 0.0}
    assert select.validation_score(results) == pytest.approx(1.75 / 5)
    assert math.isnan(select.validation_score({"noise": {"metrics": {"1x": {"hamming": 0.9}}}}))


def test_ranking_by_targets_keeps_a_checkpoint_that_loses_none():
    """The mean of rates can rise while a target is lost: `rank="targets"` counts targets
    first (model 200 has the best score but misses the heightfield's 8 cm)."""
    checkpoints = {
        "100": {"score": 0.80, "success_rates": {}, "targets": {"a": True, "b": True}},
        "200": {"score": 0.85, "success_rates": {}, "targets": {"a": True, "b": False}},
        "300": {"score": float("nan"), "success_rates": {}, "targets": {"a": True, "b": True}},
    }
    assert select.best_iteration(checkpoints) == 200
    assert select.best_iteration(checkpoints, "targets") == 100
    checkpoints["250"] = {"score": 0.80, "success_rates": {}, "targets": {"a": True, "b": True}}
    assert select.best_iteration(checkpoints, "targets") == 250  # a tie: the later one
    assert select.best_iteration({}, "targets") is None
    with pytest.raises(ValueError, match="valid: score, targets"):
        select.best_iteration(checkpoints, "mean")
    checkpoints["200"]["targets"] = {"largest heightfield height crossed": False}
    table = select.format_table({"checkpoints": checkpoints})
    assert "model_200 misses: largest heightfield height crossed" in table


def test_validation_seeds_are_held_out_and_bad_names_listed():
    configs = select.validation_configs(["robustness"], seeds=3, first_seed=1000)
    assert list(configs["robustness"].seed_range()) == [1000, 1001, 1002]
    with pytest.raises(ValueError, match="valid:.*gait_tracking"):
        select.validation_configs(["nope"], seeds=3, first_seed=1000)
    limits = select.validation_configs(["terrain_limits", "transitions"], 2, 1000,
                                       ["grid_m=(0.075, 0.09)", "resolution_m=1"])
    assert limits["terrain_limits"].grid_m == (0.075, 0.09)
    assert limits["transitions"].first_seed == 1000
    with pytest.raises(SystemExit, match="grid_m"):
        select.validation_configs(["transitions"], 2, 1000, ["grid_m=(0.075,)"])


def test_selects_scores_and_resumes_on_a_tiny_run(tmp_path, monkeypatch):
    run_dir = str(tmp_path / "run")
    command = [sys.executable, "-m", "agents.train", "--task", "flat_trot", "--num-envs", "2",
               "--workers", "0", "--save-interval", "1", "--iterations", "2",
               "--log-dir", run_dir]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    config = EXPERIMENTS["gait_tracking"].config_cls().quick()
    configs = {"gait_tracking": config.__class__(**{**vars(config), "seeds": 1,
                                                    "first_seed": 1000,
                                                    "frequencies_hz": (2.0,)})}
    out_dir = str(tmp_path / "select")
    selection = select.select(run_dir, out_dir, [0, 1], configs, workers=1)
    assert set(selection["checkpoints"]) == {"0", "1"}
    assert selection["best_iteration"] in (0, 1)
    # Gait tracking shows the three stance-frequency targets, at 2.0 Hz only one of them.
    assert list(selection["checkpoints"]["1"]["targets"]) == [
        "flat 2.0 Hz / 0.6 m/s Hamming similarity",
        "stance frequency error at 2.0 Hz (worst foot)"]
    with open(os.path.join(out_dir, "selection.json")) as handle:
        saved = json.load(handle)
    assert saved["checkpoints"] == selection["checkpoints"]
    assert os.path.isfile(os.path.join(out_dir, "model_1", "policy.pt"))
    # Scored checkpoints are not run again; other settings start the selection again.
    monkeypatch.setattr(select, "run_experiments", lambda *a, **k: pytest.fail("re-ran"))
    assert select.select(run_dir, out_dir, [0, 1], configs, workers=1)["checkpoints"] == \
        selection["checkpoints"]
    assert select.format_table(saved).splitlines()[0].startswith("iteration  score")


def test_cli_names_a_missing_run_and_a_bad_checkpoint(tmp_path):
    with pytest.raises(SystemExit, match="no run directory"):
        select.main([str(tmp_path / "missing")])
    (tmp_path / "model_0.pt").write_bytes(b"junk")
    with pytest.raises(SystemExit, match="model_0.pt is not an agents.train checkpoint"):
        select.main([str(tmp_path), "--workers", "1"])
    (tmp_path / "select").mkdir(exist_ok=True)
    (tmp_path / "select" / "selection.json").write_text("{")
    with pytest.raises(SystemExit, match="not a selection file"):
        select.main([str(tmp_path), "--workers", "1"])
