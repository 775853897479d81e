"""The benchmarks' command lines run and write what they measured (numbers are not tested:
they depend on the machine; `benchmarks/NOTES.md` records them)."""

import json
import os
import subprocess
import sys

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_benchmark(module: str, out: str, *args: str) -> dict:
    command = [sys.executable, "-m", f"benchmarks.{module}", *args, "--out", out]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    with open(out) as f:
        return json.load(f)


def test_throughput_replays_the_env_with_raw_physics_and_writes_its_provenance(tmp_path):
    for batch in ("0", "2"):
        written = run_benchmark("throughput", str(tmp_path / f"t{batch}.json"), "--tasks",
                                "stairs_trot", "--steps", "60", "--batch", batch)
        row = written["results"]["stairs_trot"]
        assert row["same_trajectory"]  # the raw replay reached the env's states
        assert 0.0 < row["ratio"] < 1.5 and row["env_steps_per_s"] > 0
        assert written["batch"] == int(batch) and written["software"]["mujoco"]
        assert "cores" in written["machine"]


def test_composer_floor_steps_a_task_that_does_nothing_but_the_physics(tmp_path):
    written = run_benchmark("composer_floor", str(tmp_path / "floor.json"), "--terrains",
                            "hurdles", "--steps", "60")
    rows = written["results"]["hurdles"]
    assert set(rows) == {"none", "heightmap"}
    assert all(row["same_trajectory"] and 0.0 < row["ratio"] < 1.5 for row in rows.values())


def test_gym_vector_compares_ours_with_gymnasium_s_vectorisers(tmp_path):
    written = run_benchmark("gym_vector", str(tmp_path / "gv.json"), "--envs", "2",
                            "--workers", "1", "--steps", "10", "--repeats", "1")
    row = written["results"]["2"]
    assert {"sync", "async", "ours 1w", "ours 1w / sync", "ours 1w / async"} <= set(row)
    assert all(value > 0 for value in row.values())


def test_env_phases_split_one_env_s_step(tmp_path):
    written = run_benchmark("env_phases", str(tmp_path / "phases.json"), "--tasks",
                            "hurdles_trot", "--steps", "40", "--warmup", "5")
    row = written["results"]["hurdles_trot"]
    phases = ("before_step", "mj_step", "step_physics", "after_step", "observation update",
              "should_terminate_episode", "get_discount", "get_reward")
    assert all(row[phase] > 0 for phase in phases)
    assert sum(row[phase] for phase in phases) < row["env.step"]
    assert 0.0 < row["mj_step / env.step"] < 1.0


def test_physics_limit_replays_a_recording_on_every_process():
    from benchmarks.physics_limit import limit, record

    recording = record("flat_trot", 10)
    assert recording.states.shape[0] == recording.controls.shape[0] == 10
    assert limit(recording, processes=2, repeats=1) > 0.0


def test_ppo_reports_its_samples_per_s_against_the_physics_limit(tmp_path):
    written = run_benchmark("ppo", str(tmp_path / "ppo.json"), "--task", "flat_trot",
                            "--workers", "0", "--stepping", "batched", "--num-envs", "4",
                            "--steps-per-env", "8", "--iterations", "1", "--warmup", "0",
                            "--limit-steps", "20")
    limit = written["physics_limit"]
    assert limit["control_steps_per_s"] > 0 and limit["driven_by"] == "random actions"
    row = written["results"][0]
    assert row["fraction_of_physics_limit"] == row["samples_per_s"] / limit[
        "control_steps_per_s"]


def test_trajectory_hashes_repeat_and_compare(tmp_path):
    paths = [str(tmp_path / f"h{i}.json") for i in range(2)]
    for path in paths:
        command = [sys.executable, "-m", "benchmarks.trajectory_hashes", path, "--steps", "3"]
        result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
        assert result.returncode == 0, result.stderr[-3000:]
    with open(paths[0]) as f:
        hashes = json.load(f)
    assert len(hashes) == 26 and all(len(value) == 16 for value in hashes.values())
    same = subprocess.run([sys.executable, "-m", "benchmarks.trajectory_hashes", "--compare",
                           *paths], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert same.returncode == 0 and "every hash the same" in same.stdout
    hashes["flat_trot"] = "0" * 16
    with open(paths[1], "w") as f:
        json.dump(hashes, f)
    moved = subprocess.run([sys.executable, "-m", "benchmarks.trajectory_hashes", "--compare",
                            *paths], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert moved.returncode == 1 and "moved: flat_trot" in moved.stdout
