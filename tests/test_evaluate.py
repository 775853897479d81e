"""Evaluation suite: metrics on synthetic signals with known answers, every experiment end to
end on a tiny setting, the parallel runner, the command line and the video writer."""

from __future__ import annotations

import dataclasses
import json
import math

import mujoco
import numpy as np
import pytest

from agents import evaluate
from agents.evaluation import EXPERIMENTS, EpisodeSpec, Runner, Trace, ZeroPolicy
from agents.evaluation.dynamics import DynamicsConfig, dynamics
from agents.evaluation.limits import TerrainLimitsConfig, bracket, terrain_limits
from agents.evaluation.metrics import (
    approach_clearance,
    failure_mode,
    front_foot_trapped,
    gait_summary,
    heading_summary,
    lateral_recovery,
    limits_summary,
    obstacles_crossed,
    outcome_summary,
    rear_lag_s,
    success,
    success_interval,
    velocity_summary,
)
from agents.evaluation.report import SECTIONS, json_ready, write_outputs
from agents.evaluation.rollout import FLAT_EPISODE_STEPS, course_episode_steps
from agents.evaluation.video import contact_strip

DT = 0.025
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
OK_LIMITS = {"all_ok": True, "q_violation_rad": 0.0, "qdot_violation_radps": 0.0,
             "tau_violation_nm": 0.0}


def make_trace(steps: int = 200, settle_s: float = 0.0, **fields) -> Trace:
    """A synthetic episode: zeros and all-swing contacts unless given."""
    zeros, zeros4 = np.zeros(steps), np.zeros((steps, 4))
    rows = dict(x=zeros, y=zeros, vx=zeros, yaw=zeros, speed_cmd=zeros, freq_cmd=zeros,
                ref=zeros4 - 1, contact=zeros4 - 1, ground_fraction=zeros4, foot_x=zeros4,
                foot_z=zeros4, foot_clearance=zeros4)
    rest = dict(fell=False, launch_steps=(), obstacle_intervals=(), course_end_x_m=0.0,
                limits=dict(OK_LIMITS))
    for key, value in fields.items():
        (rows if key in rows else rest)[key] = value
    return Trace(spec=EpisodeSpec(settle_s=settle_s), dt=DT, **rows, **rest)


def trot(steps: int, frequency_hz: float = 2.0, shift_steps: int = 0) -> np.ndarray:
    """Ideal trot contacts (T, 4), FR/RL in phase, FL/RR opposite; duty factor 0.5."""
    period = int(round(1.0 / (frequency_hz * DT)))
    k = np.arange(steps) + shift_steps
    first = np.where((k % period) < period // 2, 1.0, -1.0)
    return np.stack([first, -first, -first, first], axis=1)


# --- metrics on synthetic signals ---------------------------------------------------------

def test_perfect_trot_hamming_one_and_half_period_shift_zero():
    ref = trot(200)
    perfect = gait_summary([make_trace(ref=ref, contact=ref, ground_fraction=(ref + 1) / 2)])
    assert perfect["hamming"] == 1.0 and perfect["hamming_per_foot"] == [1.0] * 4
    assert perfect["hamming_fractional"] == 1.0
    assert perfect["gait_frequency_hz_per_foot"] == pytest.approx([2.0] * 4)
    assert perfect["duty_factor_per_foot"] == pytest.approx([0.5] * 4)
    shifted = trot(200, shift_steps=10)  # half of the 20-step period
    inverted = gait_summary([make_trace(ref=ref, contact=shifted,
                                        ground_fraction=(shifted + 1) / 2)])
    assert inverted["hamming"] == 0.0 and inverted["hamming_fractional"] == 0.0


def test_all_stance_against_trot_is_one_half():
    ref = trot(200)
    stance = np.ones_like(ref)
    assert gait_summary([make_trace(ref=ref, contact=stance)])["hamming"] == 0.5


def test_constant_velocity_rmse_is_the_offset_and_settling_is_excluded():
    vx = np.full(200, 0.5)
    vx[:80] = 5.0  # inside the 2 s settling window: ignored
    summary = velocity_summary([make_trace(vx=vx, speed_cmd=np.full(200, 0.6), settle_s=2.0)])
    assert summary["rmse_mps"] == pytest.approx(0.1)
    assert summary["bias_mps"] == pytest.approx(-0.1)
    assert summary["std_mps"] == pytest.approx(0.0, abs=1e-9)
    assert summary["episode_mean_mps"] == pytest.approx([0.5])


def test_heading_summary_reads_a_crab_walk_after_settling():
    # 2 s of settling facing the course, then the trunk turned 0.4 rad right of it.
    yaw = np.where(np.arange(200) * DT < 2.0, 0.0, -0.4)
    summary = heading_summary([make_trace(yaw=yaw, settle_s=2.0)])
    assert summary == pytest.approx({"yaw_mean_rad": -0.4, "yaw_rms_rad": 0.4})
    assert math.isnan(heading_summary([make_trace(steps=10, settle_s=2.0)])["yaw_mean_rad"])


def test_episode_shorter_than_settling_gives_nan():
    summary = velocity_summary([make_trace(steps=10, settle_s=2.0)])
    assert math.isnan(summary["rmse_mps"])
    assert math.isnan(gait_summary([make_trace(steps=10, settle_s=2.0)])["hamming"])


def test_success_needs_the_whole_course_no_fall_and_staying_on_it():
    course = dict(obstacle_intervals=((1.5, 3.5),), course_end_x_m=3.5)
    x = np.linspace(0.0, 4.2, 200)
    assert success(make_trace(x=x, **course))
    assert not success(make_trace(x=x * 0.9, **course))  # stopped at 3.78 < 3.5 + 0.5
    assert not success(make_trace(x=x, fell=True, **course))
    assert not success(make_trace(x=x, y=np.full(200, 2.0), **course))  # went around
    assert success(make_trace())  # flat ground: no fall is enough
    summary = outcome_summary([make_trace(x=x, **course), make_trace(fell=True, **course)])
    assert summary["success_rate"] == 0.5 and summary["fall_rate"] == 0.5
    assert summary["success_interval"] == list(success_interval(1, 2))
    assert failure_mode(make_trace(x=x, **course)) is None
    three = dict(obstacle_intervals=((1.0, 1.2), (2.0, 2.2), (3.0, 3.5)), course_end_x_m=3.5)
    assert obstacles_crossed(make_trace(x=np.linspace(0.0, 2.5, 50), **three)) == 2 / 3
    assert math.isnan(obstacles_crossed(make_trace()))
    assert failure_mode(make_trace(x=x * 0.9, **course)) == "too_slow"
    assert failure_mode(make_trace(x=x, y=np.full(200, 2.0), **course)) == "left_course"
    # a fall outranks the rest: it also ended short of the course, and sideways
    assert failure_mode(make_trace(x=x * 0.5, y=np.full(200, 2.0), fell=True, **course)) == "fell"


def test_success_interval_is_wilsons_score_interval():
    """19 of 20 seeds: 95 % with a 95 % interval of 76.4-99.1 %; 20 of 20 cannot tell 100 %
    from 84 %. Wilson: (k + z^2/2 +- z sqrt(k (n - k) / n + z^2 / 4)) / (n + z^2)."""
    z = 1.959964
    for k, n in ((19, 20), (20, 20), (13, 20), (1, 2)):
        centre, half = k + z * z / 2, z * math.sqrt(k * (n - k) / n + z * z / 4)
        low, high = success_interval(k, n)
        assert low == pytest.approx((centre - half) / (n + z * z), abs=1e-5)
        assert high == pytest.approx((centre + half) / (n + z * z), abs=1e-5)
    assert success_interval(19, 20) == pytest.approx((0.7639, 0.9911), abs=1e-4)
    assert success_interval(20, 20)[1] == 1.0
    assert all(math.isnan(v) for v in success_interval(0, 0))


def test_lateral_recovery_known_push_and_return():
    y = np.zeros(200)
    y[50:60] = np.linspace(0.05, 0.5, 10)  # pushed 0.5 m over 10 steps
    y[60:100] = np.linspace(0.5, 0.0, 40)  # and walked back
    (impact,) = lateral_recovery(y, [50], DT, window_s=4.0, tol_m=0.1)
    assert impact["peak_deviation_m"] == pytest.approx(0.5)
    assert impact["recovered"]
    first_back = 60 + int(np.nonzero(np.linspace(0.5, 0.0, 40) <= 0.1)[0][0])
    assert impact["recovery_time_s"] == pytest.approx((first_back - 50 + 1) * DT)
    y[60:] = 0.5  # never comes back
    (stuck,) = lateral_recovery(y, [50], DT)
    assert not stuck["recovered"] and math.isnan(stuck["recovery_time_s"])


def test_approach_clearance_takes_front_feet_before_the_riser():
    foot_x = np.tile(np.linspace(0.0, 2.0, 200)[:, None], (1, 4))
    clearance = np.zeros((200, 4))
    near = (foot_x[:, 0] >= 1.3) & (foot_x[:, 0] < 1.5)
    clearance[near, 0], clearance[near, 1] = 0.12, 0.08
    clearance[:, 2:] = 1.0  # rear feet do not count
    trace = make_trace(foot_x=foot_x, foot_clearance=clearance,
                       obstacle_intervals=((1.5, 3.5),), course_end_x_m=3.5)
    assert approach_clearance(trace, approach_m=0.3) == pytest.approx(0.10)


def test_bracket_and_limits_summary():
    grid = (0.03, 0.06, 0.09, 0.12)
    rates = {0.03: 1.0, 0.06: 0.95, 0.09: 0.5, 0.12: 1.0}  # non-monotonic above the failure
    assert bracket(rates, grid, 0.9) == (0.06, 0.09)
    assert bracket({h: 0.0 for h in grid}, grid, 0.9) == (0.0, 0.03)
    assert bracket({h: 1.0 for h in grid}, grid, 0.9) == (0.12, None)
    bad = {**OK_LIMITS, "all_ok": False, "q_violation_rad": 0.02}
    summary = limits_summary([OK_LIMITS, bad])
    assert summary == {"episodes": 2, "all_ok": False, "episodes_ok": 1,
                       "q_violation_rad": 0.02, "qdot_violation_radps": 0.0,
                       "tau_violation_nm": 0.0}


def test_rear_lag_is_the_rear_feet_time_behind_the_front_at_each_obstacle():
    # Feet walk at 0.5 m/s; front feet 0.4 m ahead of the rear ones, which also stall 1 s
    # (40 steps) at the second obstacle's riser: lags 0.8 s and 1.8 s.
    t = np.arange(400) * DT
    front = 0.4 + 0.5 * t
    rear = 0.5 * t
    stall_x = 2.9
    stalled = np.where(rear < stall_x, rear, np.maximum(stall_x, 0.5 * (t - 1.0)))
    foot_x = np.stack([front, front, stalled, stalled], axis=1)
    course = dict(obstacle_intervals=((1.0, 1.06), (3.0, 3.06)), course_end_x_m=3.06)
    assert rear_lag_s(make_trace(steps=400, foot_x=foot_x, **course)) == pytest.approx(
        (0.8 + 1.8) / 2, abs=DT)
    # an obstacle the rear feet never passed is left out; none passed at all: NaN
    far = dict(obstacle_intervals=((1.0, 1.06), (9.0, 9.06)), course_end_x_m=9.06)
    assert rear_lag_s(make_trace(steps=400, foot_x=foot_x, **far)) == pytest.approx(0.8, abs=DT)
    assert math.isnan(rear_lag_s(make_trace(**course)))


def test_front_foot_trapped_behind_a_bar_the_base_passed():
    course = dict(obstacle_intervals=((1.0, 1.06), (3.0, 3.06)), course_end_x_m=3.06)
    walking = np.tile([1.2, 1.2, 0.84, 0.84], (10, 1))  # front feet past the first bar
    caught = walking.copy()
    caught[-1, 0] = 0.97  # FR behind the bar's near edge, the base 3 cm past it
    assert not front_foot_trapped(make_trace(steps=10, x=np.full(10, 1.02), foot_x=walking,
                                             **course))
    assert front_foot_trapped(make_trace(steps=10, x=np.full(10, 1.03), foot_x=caught,
                                         **course))
    # rear feet behind a bar are normal; the base short of the bar: the foot is only behind it
    rear_behind = np.tile([1.2, 1.2, 0.9, 0.9], (10, 1))
    assert not front_foot_trapped(make_trace(steps=10, x=np.full(10, 1.03), foot_x=rear_behind,
                                             **course))
    assert not front_foot_trapped(make_trace(steps=10, x=np.full(10, 0.95), foot_x=caught,
                                             **course))
    assert not front_foot_trapped(make_trace(steps=0))


class FakeRunner:
    """Crosses every course whose obstacles are at most ``limit_m`` high (no simulation)."""

    def __init__(self, limit_m: float) -> None:
        self.limit_m = limit_m

    def run(self, specs, desc=""):
        return [make_trace(x=np.full(10, 3.0 if s.height_m <= self.limit_m else 1.0),
                           obstacle_intervals=((1.0, 2.0),), course_end_x_m=2.0)
                for s in specs]


def test_terrain_limits_grid_then_bisection_to_resolution():
    config = TerrainLimitsConfig(seeds=2, terrains=("platforms", "stairs"),
                                 grid_m=(0.03, 0.06, 0.09, 0.12), resolution_m=0.01)
    metrics = terrain_limits(config, FakeRunner(0.074))["metrics"]
    # grid: 0.06 passes, 0.09 fails; bisection: 0.075 fails, 0.0675 passes; 0.0075 <= 0.01
    assert metrics["platforms"]["limit_m"] == pytest.approx(0.0675)
    assert metrics["platforms"]["first_failure_m"] == pytest.approx(0.075)
    assert list(metrics["stairs"]["success_by_height"]) == [
        "0.030", "0.060", "0.068", "0.075", "0.090", "0.120"]
    # FakeRunner's failures stop short of the course without falling: too slow
    assert metrics["platforms"]["failures_by_height"]["0.075"] == {
        "fell": 0.0, "left_course": 0.0, "too_slow": 1.0}
    assert metrics["platforms"]["failures_by_height"]["0.060"]["too_slow"] == 0.0
    assert metrics["platforms"]["obstacles_crossed_by_height"]["0.075"] == 0.0
    assert metrics["platforms"]["obstacles_crossed_by_height"]["0.060"] == 1.0
    assert metrics["platforms"]["rear_lag_s_by_height"]["0.060"] is None  # feet never move
    assert metrics["platforms"]["front_trapped_by_height"]["0.075"] == 0.0  # base at the edge
    assert "7.5 cm: too_slow 100 %; 0 % of the obstacles crossed" in "\n".join(
        SECTIONS["terrain_limits"][1]({"metrics": metrics}))
    assert terrain_limits(config, FakeRunner(1.0))["metrics"]["stairs"]["above_grid"]


def test_course_episode_steps():
    assert course_episode_steps(EpisodeSpec(), (), 0.0, DT) == FLAT_EPISODE_STEPS
    spec = EpisodeSpec(speed_mps=0.5, settle_s=2.0, time_slack=1.0, success_margin_m=0.5)
    assert course_episode_steps(spec, ((1.0, 2.0),), 2.0, DT) == pytest.approx(
        (2.0 + 2.5 / 0.5) / DT, abs=1)


def test_json_ready_and_contact_strip():
    assert json_ready({"a": float("nan"), "b": (1.0, float("inf"))}) == {"a": None,
                                                                         "b": [1.0, None]}
    ref = list(trot(30))
    strip = contact_strip(ref, ref, width=120, window=80)
    assert strip.shape == (56, 120, 3) and strip.dtype == np.uint8


# --- experiments end to end ---------------------------------------------------------------

@pytest.mark.parametrize("name", list(EXPERIMENTS))
def test_experiment_end_to_end_tiny(name, tmp_path):
    config = EXPERIMENTS[name].config_cls().quick()
    with Runner(ZeroPolicy(), workers=1, progress=False) as runner:
        result = EXPERIMENTS[name].run(config, runner)
    assert set(result) == {"experiment", "config", "metrics", "limits", "series"}
    assert result["limits"]["episodes"] > 0
    paths = write_outputs({name: result}, str(tmp_path))
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert name in metrics and "series" not in metrics[name]
    assert (tmp_path / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    assert f"{name}" in (tmp_path / "report.md").read_text()
    assert len(paths) == 4
    if name == "gait_tracking":  # a standing robot keeps facing the course
        assert abs(metrics[name]["metrics"]["2.0Hz"]["yaw_mean_rad"]) < 0.05
        assert "trunk yaw deg" in (tmp_path / "report.md").read_text()
    if name == "noise":  # a standing robot: speed error = the command, all-stance Hamming
        one = metrics[name]["metrics"]["1x"]
        assert one["velocity_rmse_mps"] == pytest.approx(0.6, abs=0.05)
        assert one["hamming"] == pytest.approx(0.5, abs=0.05)
        assert one["fall_rate"] == 0.0
    if name == "robustness":  # quick mode throws at the start: the cube must hit the robot
        assert metrics[name]["metrics"]["platforms"]["launches_mean"] == 1.0
        assert metrics[name]["metrics"]["platforms"]["peak_deviation_m"] > 0.05
    if name == "terrain_limits":  # a standing robot crosses nothing
        assert metrics[name]["metrics"]["platforms"]["limit_m"] == 0.0


def test_dynamics_runs_each_case_on_every_course():
    """A standing robot under two cases on three courses: 2 x 3 course episodes, none crossed,
    reported per course (a terrain at two heights apart) and pooled."""
    config = dataclasses.replace(DynamicsConfig().quick(), seeds=1,
                                 cases=("nominal", "payload_+3kg"),
                                 courses=(("stairs", 0.07), ("stairs", 0.09), ("hurdles", None)))
    with Runner(ZeroPolicy(), workers=1, progress=False) as runner:
        result = dynamics(config, runner)
    assert result["limits"]["episodes"] == 2 + 6
    for case in ("nominal", "payload_+3kg"):
        m = result["metrics"][case]
        assert m["course_success_rate"] == 0.0 and m["course_q_violation_rad"] is not None
        assert set(m["courses"]) == {"stairs 0.07", "stairs 0.09", "hurdles"}
    with pytest.raises(ValueError, match="terrain of"):
        DynamicsConfig(courses=(("lava", None),))


def test_runner_pool_matches_in_process_and_keeps_order():
    specs = [EpisodeSpec(seed=s, episode_steps=20 + s, noise_scale=5.0) for s in range(3)]
    with Runner("zero", workers=1, progress=False) as runner:
        local = runner.run(specs)
    with Runner("zero", workers=2, progress=False) as runner:
        pooled = runner.run(specs)
    assert [t.steps for t in pooled] == [20, 21, 22]
    for a, b in zip(local, pooled, strict=True):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.contact, b.contact)


# --- command line -------------------------------------------------------------------------

def test_cli_all_quick_then_report(tmp_path, capsys):
    out = str(tmp_path / "eval")
    assert evaluate.main(["all", "--policy", "zero", "--quick", "--out", out, "--workers", "2",
                          "--no-progress", "--set", "episode_steps=50"]) == 0
    metrics = json.loads((tmp_path / "eval" / "metrics.json").read_text())
    assert list(metrics) == list(EXPERIMENTS)
    assert all(metrics[n]["config"]["seeds"] == 2 for n in EXPERIMENTS)
    assert all(metrics[n]["config"]["episode_steps"] == 50 for n in EXPERIMENTS)
    # Each result records the libraries and CPU it was measured on; the report says them.
    software = metrics["transitions"]["meta"]["provenance"]["software"]
    assert software["mujoco"] == mujoco.__version__ and software["numpy"] == np.__version__
    assert "Measured with python" in (tmp_path / "eval" / "report.md").read_text()
    for name in EXPERIMENTS:
        assert (tmp_path / "eval" / f"{name}.png").read_bytes()[:8] == PNG_MAGIC
    (tmp_path / "eval" / "report.md").unlink()
    assert evaluate.main(["report", "--out", out]) == 0
    assert "Hardware limits" in (tmp_path / "eval" / "report.md").read_text()


def test_cli_batched_and_one_by_one_agree(tmp_path):
    """The default steps each setting's seeds as one batch; --one-by-one steps each episode
    alone: the metrics are equal, with the shipped policy on the thrown-cube courses (the
    schedule, a cube before each obstacle) and under 10x noise."""
    common = ["--policy", "agents/pretrained/trot", "--quick", "--workers", "1",
              "--no-progress", "--set", "episode_steps=150", "--seeds", "2"]
    for experiment in ("robustness", "noise"):
        assert evaluate.main([experiment, *common, "--out", str(tmp_path / "batched")]) == 0
        assert evaluate.main([experiment, *common, "--out", str(tmp_path / "alone"),
                              "--one-by-one"]) == 0
    batched = json.loads((tmp_path / "batched" / "metrics.json").read_text())
    alone = json.loads((tmp_path / "alone" / "metrics.json").read_text())
    for experiment in ("robustness", "noise"):
        assert batched[experiment]["metrics"] == alone[experiment]["metrics"]


def test_cli_rejects_unknown_override():
    with pytest.raises(SystemExit):
        evaluate.main(["noise", "--policy", "zero", "--set", "no_such_field=1"])


def test_cli_video_writes_gif_or_skips(tmp_path, capsys):
    path = tmp_path / "rollout.gif"
    assert evaluate.main(["video", "--policy", "zero", "--out", str(path), "--seconds", "0.25",
                          "--size", "64x48"]) == 0
    captured = capsys.readouterr()
    if "video skipped" in captured.err:
        pytest.skip(captured.err)
    assert path.read_bytes()[:3] == b"GIF"


def test_each_policy_is_evaluated_under_the_steering_it_was_trained_with(tmp_path):
    """`Policy.steering_time_constant_s` comes from the manifest beside the file: `trot` was
    trained with the authors' one-step law (0.025 s), `trot_rear` (stage 15) with 0.5 s; a
    file without a manifest names none. `for_policy` fills a spec that leaves it open."""
    pytest.importorskip("torch")
    import dataclasses
    import shutil

    from agents.evaluation.rollout import for_policy, load_policy
    from loco_suite.tasks.commands import STEERING_TIME_CONSTANT_S

    trot, rear = load_policy("agents/pretrained/trot"), load_policy("agents/pretrained/trot_rear")
    assert (trot.steering_time_constant_s, rear.steering_time_constant_s) == (0.025, 0.5)
    shutil.copy("agents/pretrained/trot/policy.pt", tmp_path / "policy.pt")
    bare = load_policy(str(tmp_path))
    assert bare.steering_time_constant_s is None
    spec = EpisodeSpec(task="flat_trot")
    assert spec.steering_time_constant_s is None
    assert for_policy(spec, trot).steering_time_constant_s == 0.025
    assert for_policy(spec, rear).steering_time_constant_s == 0.5
    assert for_policy(spec, bare).steering_time_constant_s == STEERING_TIME_CONSTANT_S
    assert for_policy(spec, ZeroPolicy()).steering_time_constant_s == STEERING_TIME_CONSTANT_S
    forced = dataclasses.replace(spec, steering_time_constant_s=0.5)
    assert for_policy(forced, trot).steering_time_constant_s == 0.5
    # What `agents.evaluate` records in each result's meta.
    assert evaluate.steering_of_run("agents/pretrained/trot", {}) == 0.025
    assert evaluate.steering_of_run("agents/pretrained/trot/policy.pt", {}) == 0.025
    assert evaluate.steering_of_run("agents/pretrained/trot_rear", {}) == 0.5
    assert evaluate.steering_of_run(str(tmp_path), {}) == STEERING_TIME_CONSTANT_S
    assert evaluate.steering_of_run("zero", {}) == STEERING_TIME_CONSTANT_S
    assert evaluate.steering_of_run("agents/pretrained/trot",
                                    {"steering_time_constant_s": 0.5}) == 0.5
