"""The training CLI: a 2-iteration run checkpoints, resumes, exports; the policy loader."""

import dataclasses
import json
import os
import shutil
import subprocess
import sys

import mujoco
import numpy as np
import pytest

torch = pytest.importorskip("torch")

import loco_suite  # noqa: E402
from agents import policy as policy_module  # noqa: E402
from agents.train import CheckpointingRunner, latest_checkpoint, train  # noqa: E402
from agents.train_config import PRESETS, TrainConfig  # noqa: E402
from loco_suite.tasks.commands import STEERING_TIME_CONSTANT_S  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def run_cli(*args):
    command = [sys.executable, "-m", "agents.train", "--task", "flat_trot", "--num-envs", "4",
               "--workers", "2", "--save-interval", "1", *args]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout[result.stdout.index("{"):])


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    log_dir = str(tmp_path_factory.mktemp("run"))
    first = run_cli("--iterations", "2", "--log-dir", log_dir)
    return log_dir, first


def test_cli_trains_checkpoints_and_exports(trained_run):
    log_dir, summary = trained_run
    rollout = PRESETS["fast"].num_steps_per_env
    assert summary["iterations"] == 2 and summary["samples"] == 2 * 4 * rollout
    assert latest_checkpoint(log_dir).endswith("model_1.pt")
    assert summary["export_max_abs_error"] < 1e-4
    checkpoint = torch.load(latest_checkpoint(log_dir), weights_only=False)
    assert checkpoint["iter"] == 1
    assert checkpoint["infos"]["run_config"]["task"] == "flat_trot"
    assert 0 < checkpoint["infos"]["wall_clock_s_total"] <= summary["wall_clock_s_total"]


def test_resume_continues_the_iteration_count(trained_run):
    log_dir, _ = trained_run
    # A second stage may change the rollout length and PPO settings; samples add up.
    summary = run_cli("--iterations", "3", "--log-dir", log_dir, "--resume",
                      "--steps-per-env", "12", "--ppo", '{"entropy_coef": 0.0}')
    assert summary["resumed_from"].endswith("model_1.pt")
    assert summary["iterations"] == 3
    assert summary["samples"] == 2 * 4 * PRESETS["fast"].num_steps_per_env + 1 * 4 * 12
    assert latest_checkpoint(log_dir).endswith("model_2.pt")


def test_resume_with_nothing_left_finalises_the_checkpoint(trained_run):
    # A stage stopped at a checkpoint is finalised (exports, summary) without training.
    log_dir, _ = trained_run
    newest = os.path.join(log_dir, "model_2.pt")
    checkpoint = torch.load(newest, weights_only=False)
    checkpoint["infos"]["averaged_iterations"] = [1, 2]  # as agents.average writes
    torch.save(checkpoint, newest)
    before = run_cli("--iterations", "3", "--log-dir", log_dir, "--resume")
    assert before["iterations"] == 3 and before["checkpoint"].endswith("model_2.pt")
    rollout = PRESETS["fast"].num_steps_per_env
    assert before["samples"] == 2 * 4 * rollout + 1 * 4 * 12  # no phantom iteration
    assert before["export_max_abs_error"] < 1e-4
    infos = torch.load(newest, weights_only=False)["infos"]
    assert infos["averaged_iterations"] == [1, 2]  # the finalised checkpoint keeps its infos
    assert infos["run_config"]["task"] == "flat_trot"


def test_exported_policy_drives_an_environment(trained_run):
    log_dir, _ = trained_run
    for name in ("policy.pt", "policy.onnx"):
        policy = policy_module.load(os.path.join(log_dir, name))
        env = loco_suite.load("a1", "stairs_trot", seed=0)
        timestep = env.reset()
        for _ in range(5):
            action = policy(timestep.observation)
            assert action.shape == (12,) and np.isfinite(action).all()
            timestep = env.step(action)
    assert isinstance(policy_module.load(log_dir), policy_module.Policy)


def test_any_checkpoint_exports_a_policy_that_matches_the_final_one(trained_run, tmp_path):
    from agents.export import export_checkpoint

    log_dir, _ = trained_run
    assert export_checkpoint(latest_checkpoint(log_dir), str(tmp_path)) < 1e-4
    # The newest checkpoint is the one the run exported at its end: same actions.
    observation = loco_suite.load("a1", "flat_trot", seed=3).reset().observation
    ours = policy_module.load(str(tmp_path))(observation)
    theirs = policy_module.load(os.path.join(log_dir, "policy.pt"))(observation)
    np.testing.assert_allclose(ours, theirs, atol=1e-5)
    with pytest.raises(FileNotFoundError, match="no checkpoint file"):
        export_checkpoint(str(tmp_path / "model_9.pt"), str(tmp_path))
    (tmp_path / "junk.pt").write_bytes(b"junk")
    with pytest.raises(ValueError, match="junk.pt"):
        export_checkpoint(str(tmp_path / "junk.pt"), str(tmp_path))


def test_bad_inputs_give_clear_errors(tmp_path):
    with pytest.raises(ValueError, match="valid presets"):
        TrainConfig.from_preset("turbo")
    with pytest.raises(FileNotFoundError, match="policy"):
        policy_module.load(str(tmp_path))
    broken = tmp_path / "policy.pt"
    broken.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="policy.pt"):
        policy_module.load(str(broken))
    assert set(PRESETS) == {"paper", "fast"}
    assert PRESETS["paper"].ppo.learning_rate == 3e-5 and PRESETS["paper"].ppo.clip_param == 0.4


def test_a_training_checkpoint_passed_as_a_policy_names_the_export(trained_run):
    log_dir, _ = trained_run
    with pytest.raises(ValueError, match="training checkpoint.*agents.export"):
        policy_module.load(latest_checkpoint(log_dir))


def test_a_wall_clock_budget_stops_after_its_iteration_and_exports(tmp_path, monkeypatch):
    config = TrainConfig(task="flat_trot", num_envs=4, num_workers=0, iterations=50,
                         save_interval=10)
    log_dir = str(tmp_path / "budget")
    summary = train(config, log_dir, wall_clock_budget_s=1e-6)  # spent in the first iteration
    assert summary["iterations"] == 1 and summary["samples"] == 4 * config.num_steps_per_env
    assert latest_checkpoint(log_dir).endswith("model_0.pt")
    assert summary["export_max_abs_error"] < 1e-4 and summary["wall_clock_budget_s"] == 1e-6
    assert os.path.exists(os.path.join(log_dir, "policy.onnx"))
    again = train(config, log_dir, resume=True, wall_clock_budget_s=1e-6)  # nothing left
    assert again["iterations"] == 1 and again["samples"] == summary["samples"]
    more = train(dataclasses.replace(config, iterations=2), log_dir, resume=True,
                 wall_clock_budget_s=3600.0)  # the iterations end it first
    assert more["iterations"] == 2
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="wall_clock_budget_s"):
            train(config, log_dir, wall_clock_budget_s=bad)
    from agents import train as train_module
    from agents.distributed import RankLayout
    monkeypatch.setattr(train_module, "layout_for", lambda c: (
        RankLayout(2, 0, 0, 2, "cpu", 0, 0), c))
    with pytest.raises(ValueError, match="torchrun"):
        train(config, log_dir, wall_clock_budget_s=60.0)


def test_a_checkpoint_without_optimiser_state_fine_tunes(trained_run, tmp_path):
    # agents.ship drops the Adam state; resuming such a checkpoint starts a fresh optimiser.
    log_dir, _ = trained_run
    state = torch.load(latest_checkpoint(log_dir), weights_only=False)
    del state["optimizer_state_dict"]
    fine_tune_dir = tmp_path / "fine_tune"
    fine_tune_dir.mkdir()
    torch.save(state, fine_tune_dir / f"model_{state['iter']}.pt")
    summary = run_cli("--iterations", str(state["iter"] + 2), "--log-dir", str(fine_tune_dir),
                      "--resume")
    assert summary["iterations"] == state["iter"] + 2
    resumed = torch.load(latest_checkpoint(str(fine_tune_dir)), weights_only=False)
    assert "optimizer_state_dict" in resumed


def test_beta_distribution_keeps_actions_inside_the_clip(tmp_path):
    config = TrainConfig(task="flat_trot", num_envs=4, num_workers=0, iterations=2,
                         distribution="beta",
                         task_kwargs={"actions": {"clip_rad": 0.4}})
    cfg = config.rsl_rl_cfg("t")["actor"]["distribution_cfg"]
    assert cfg == {"class_name": "BetaDistribution", "action_range": (-0.4, 0.4)}
    summary = train(config, str(tmp_path))
    assert summary["export_max_abs_error"] < 1e-4
    policy = policy_module.load(str(tmp_path))
    rng = np.random.default_rng(0)
    actions = np.stack([policy.vector(rng.normal(0.0, 3.0, size=268)) for _ in range(50)])
    assert np.all(np.abs(actions) < 0.4)  # the deterministic output too: the Beta's mean
    with pytest.raises(ValueError, match="valid|one of"):
        TrainConfig(distribution="cauchy")
    with pytest.raises(TypeError, match="noise_correlation"):  # a removed option
        TrainConfig(distribution="beta", noise_correlation=0.9)


def test_train_config_selects_the_distribution():
    default = TrainConfig().rsl_rl_cfg("r")["actor"]["distribution_cfg"]
    assert default["class_name"] == "BetaDistribution"  # the fast preset's
    gaussian = TrainConfig.from_preset("paper").rsl_rl_cfg("r")["actor"]["distribution_cfg"]
    assert gaussian["class_name"] == "GaussianDistribution"


def test_old_run_configs_load_unless_they_used_a_removed_option(trained_run, tmp_path):
    from agents.export import run_config_of
    from agents.train_config import REMOVED_OPTIONS

    shipped = run_config_of(os.path.join(REPO, "agents", "pretrained", "trot_rear",
                                         "checkpoint.pt"))  # saved every removed option, off
    assert shipped.mirror_loss_coef == 5.0 and shipped.distribution == "beta"
    log_dir, _ = trained_run
    state = torch.load(latest_checkpoint(log_dir), weights_only=False)
    state["infos"]["run_config"].update(REMOVED_OPTIONS)
    old = tmp_path / "model_old.pt"
    torch.save(state, old)
    assert run_config_of(str(old)).task == "flat_trot"
    for option, value in {"noise_correlation": 0.9, "mean_bound": 0.6,
                          "action_bound_penalty": 2.0, "symmetry_augmentation": True}.items():
        state["infos"]["run_config"].update(REMOVED_OPTIONS, **{option: value})
        torch.save(state, old)
        with pytest.raises(ValueError, match=f"model_old.pt was trained with .*{option}.*removed"):
            run_config_of(str(old))


def test_corrupt_checkpoint_names_the_file(trained_run, tmp_path):
    log_dir, _ = trained_run
    bad = tmp_path / "model_0.pt"
    state = torch.load(latest_checkpoint(log_dir), weights_only=False)
    state["actor_state_dict"] = {"mlp.0.weight": torch.zeros(3, 3)}
    torch.save(state, bad)
    from agents.train import make_env
    config = TrainConfig(task="flat_trot", num_envs=2, num_workers=0)
    env = make_env(config)
    try:
        runner = CheckpointingRunner(env, config.rsl_rl_cfg("t"), None, config)
        with pytest.raises(ValueError, match="model_0.pt"):
            runner.load(str(bad))
    finally:
        env.close()


def test_sigkill_mid_run_resumes_from_newest_complete_checkpoint(tmp_path):
    import signal
    import time

    log_dir = str(tmp_path / "killed")
    command = [sys.executable, "-m", "agents.train", "--task", "flat_trot", "--num-envs", "4",
               "--workers", "1", "--save-interval", "1", "--iterations", "200",
               "--log-dir", log_dir]
    process = subprocess.Popen(command, cwd=REPO, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            newest = latest_checkpoint(log_dir) if os.path.isdir(log_dir) else None
            if newest and int(newest.rsplit("_", 1)[1].split(".")[0]) >= 2:
                break
            time.sleep(0.2)
        os.killpg(process.pid, signal.SIGKILL)  # the trainer and its workers
    finally:
        process.wait(timeout=30)
    killed_at = latest_checkpoint(log_dir)
    # Complete (atomic writes leave no torn file), with the killed session's time on its clock.
    killed_s = torch.load(killed_at, weights_only=False)["infos"]["wall_clock_s_total"]
    assert killed_s > 0
    iteration = int(killed_at.rsplit("_", 1)[1].split(".")[0])
    summary = run_cli("--iterations", str(iteration + 2), "--log-dir", log_dir, "--resume")
    assert summary["resumed_from"] == killed_at
    assert summary["iterations"] == iteration + 2
    assert summary["wall_clock_s_total"] == pytest.approx(
        killed_s + summary["wall_clock_s_this_session"])


def test_vec_env_shares_per_terrain_levels_with_every_sub_env():
    from agents.vec_env import RslRlVecEnv
    from loco_suite.wrappers.batched import BatchedEnv, TaskFactory

    curriculum = {"terrains": ["platforms", "stairs"], "per_terrain": True,
                  "demote_window": 2}
    batched = BatchedEnv(TaskFactory("a1", "curriculum_trot", {"curriculum": curriculum}),
                         num_envs=2, num_workers=0)
    try:
        vec = RslRlVecEnv(batched)
        sub_envs = batched._res.group._envs
        sub_envs[0].task._reports.append((True, 1, "stairs", True))
        vec._update_curriculum(done_any=True)
        assert vec.curriculum_state()["levels"] == {"platforms": 1, "stairs": 2}
        assert [env.task.curriculum.terrain_level("stairs") for env in sub_envs] == [2, 2]
        for _ in range(2):  # two failed attempts at level 2: back to 1 everywhere
            sub_envs[1].task._reports.append((False, 2, "stairs", True))
        vec._update_curriculum(done_any=True)
        assert [env.task.curriculum.terrain_level("stairs") for env in sub_envs] == [1, 1]
    finally:
        batched.close()


def test_ship_writes_a_portable_manifest_without_optimiser_state(trained_run, tmp_path):
    from agents.ship import REPO_ROOT, ship

    log_dir, _ = trained_run
    manifest = ship(log_dir, str(tmp_path / "shipped"))
    assert manifest["config"]["encoder_path"] == os.path.join("agents", "pretrained",
                                                              "heightmap_encoder.pt")
    assert os.path.isfile(os.path.join(REPO_ROOT, manifest["config"]["encoder_path"]))
    shipped = torch.load(tmp_path / "shipped" / "checkpoint.pt", weights_only=False)
    assert "optimizer_state_dict" not in shipped
    assert os.path.isfile(tmp_path / "shipped" / "policy.onnx")
    # The steering law trained with is recorded even where the run took the task's default.
    assert manifest["steering_time_constant_s"] == STEERING_TIME_CONSTANT_S
    assert "steering_time_constant_s" not in manifest["config"]["task_kwargs"]
    # The policy input's layout, from the observation table (no rear heightmap: 268 floats).
    from loco_suite.tasks.observation_layout import input_schema
    assert manifest["input_schema"] == input_schema(False)
    assert json.loads(json.dumps(manifest["input_schema"])) == manifest["input_schema"]
    # The joint ranges a deploy controller keeps limit-aware targets inside (FR calf: the knee).
    low, high = manifest["joint_range_rad"]
    assert len(low) == len(high) == 12
    assert (low[2], high[2]) == pytest.approx((-2.69653, -0.9163))
    # The training summary and the manifest record the libraries they ran on.
    assert manifest["provenance"]["software"]["mujoco"] == mujoco.__version__
    with open(os.path.join(log_dir, "summary.json")) as f:
        assert json.load(f)["provenance"]["software"]["torch"] == torch.__version__


def test_trained_steering_is_the_runs_own_or_its_tasks_default():
    from agents.ship import trained_task

    def trained_steering_s(run_config):
        return trained_task(run_config)["steering_time_constant_s"]

    assert trained_steering_s({"task": "flat_trot",
                               "task_kwargs": {"steering_time_constant_s": 0.025}}) == 0.025
    assert trained_steering_s({"task": "stairs_trot", "task_kwargs": {}}) == \
        STEERING_TIME_CONSTANT_S
    assert trained_steering_s({"task": "flat_stand"}) is None  # standing does not steer
    assert trained_steering_s(None) is None


def test_a_manifests_recorded_steering_comes_before_its_task_kwargs(tmp_path):
    from agents.policy import load, manifest_steering_time_constant_s

    shutil.copy("agents/pretrained/trot/policy.pt", tmp_path / "policy.pt")
    manifest = {"steering_time_constant_s": 0.5,
                "config": {"task_kwargs": {"steering_time_constant_s": 0.025}}}
    (tmp_path / "manifest.json").write_text(json.dumps(manifest))
    assert load(str(tmp_path)).steering_time_constant_s == 0.5
    (tmp_path / "manifest.json").write_text(json.dumps({"steering_time_constant_s": None,
                                                        "config": manifest["config"]}))
    assert manifest_steering_time_constant_s(str(tmp_path / "policy.pt")) == 0.025


def test_refresh_replaces_only_the_evaluation_and_says_why(tmp_path):
    from agents.ship import refresh_evaluation

    (tmp_path / "manifest.json").write_text(json.dumps({"samples": 7, "evaluation": {"old": 1}}))
    (tmp_path / "metrics.json").write_text(json.dumps({"robustness": {"metrics": {}}}))
    manifest = refresh_evaluation(str(tmp_path), str(tmp_path / "metrics.json"), "new libs")
    assert manifest == {"samples": 7, "evaluation": {"robustness": {"metrics": {}}},
                        "evaluation_note": "new libs"}
    assert json.loads((tmp_path / "manifest.json").read_text()) == manifest
    with pytest.raises(ValueError, match="needs a note"):
        refresh_evaluation(str(tmp_path), str(tmp_path / "metrics.json"), " ")
    with pytest.raises(FileNotFoundError, match="no metrics.json"):
        refresh_evaluation(str(tmp_path), str(tmp_path / "missing.json"), "why")


def test_resume_skips_a_damaged_newest_checkpoint_with_a_warning(trained_run, tmp_path):
    log_dir, _ = trained_run
    damaged_run = tmp_path / "damaged"
    shutil.copytree(log_dir, damaged_run)
    newest = damaged_run / "model_1.pt"
    newest.write_bytes(newest.read_bytes()[:1000])  # truncated: torch's zip reader fails
    (damaged_run / "model_2.pt").write_bytes(b"")  # empty: EOFError
    with pytest.warns(UserWarning, match=r"skipping damaged checkpoint .*model_2\.pt"):
        assert latest_checkpoint(str(damaged_run)).endswith("model_0.pt")
    command = [sys.executable, "-m", "agents.train", "--task", "flat_trot", "--num-envs", "4",
               "--workers", "1", "--save-interval", "1", "--iterations", "2",
               "--log-dir", str(damaged_run), "--resume"]
    result = subprocess.run(command, cwd=REPO, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "skipping damaged checkpoint" in result.stderr and "model_1.pt" in result.stderr
    summary = json.loads(result.stdout[result.stdout.index("{"):])
    assert summary["resumed_from"].endswith("model_0.pt") and summary["iterations"] == 2
    assert torch.load(newest, weights_only=False)["iter"] == 1  # rewritten whole


def test_a_policy_runs_with_the_action_pipeline_it_was_trained_with(trained_run, tmp_path):
    """`Policy.actions` comes from the manifest, else from the export's trained_task.json,
    else from the run's final checkpoint (what summary.json names), and `for_policy` puts it
    in every evaluation episode: a policy trained with limit-aware targets is never evaluated
    without them, whether exported at the end of its run or from any checkpoint."""
    from agents.evaluation.rollout import EpisodeSpec, build_env, for_policy
    from agents.export import export_checkpoint

    log_dir, _ = trained_run
    with open(os.path.join(log_dir, "summary.json")) as f:
        final = os.path.basename(json.load(f)["checkpoint"])
    for name in ("policy.pt", "summary.json"):
        shutil.copy(os.path.join(log_dir, name), tmp_path)
    saved = torch.load(os.path.join(log_dir, final), map_location="cpu", weights_only=False)
    saved["infos"]["run_config"]["task_kwargs"] = {"actions": {"joint_limit_margin_rad": 0.05},
                                                   "kp_nm_per_rad": [100.0, 100.0, 200.0]}
    torch.save(saved, tmp_path / final)
    margined = policy_module.load(str(tmp_path))
    assert margined.actions == {"joint_limit_margin_rad": 0.05}
    assert margined.kp_nm_per_rad == (100.0, 100.0, 200.0)
    export_checkpoint(str(tmp_path / final), str(tmp_path / "export"))
    exported = policy_module.load(str(tmp_path / "export"))
    assert exported.actions == {"joint_limit_margin_rad": 0.05}
    assert exported.kp_nm_per_rad == (100.0, 100.0, 200.0)
    assert policy_module.load(log_dir).actions == {}
    assert policy_module.load("agents/pretrained/trot_rear").actions == {}  # its manifest's
    spec = for_policy(EpisodeSpec(task="flat_trot"), margined)
    assert spec.actions == (("joint_limit_margin_rad", 0.05),)
    env, _, _ = build_env(spec)
    assert env.task.config.actions.joint_limit_margin_rad == 0.05
    assert env.physics.bind(env.task.walker.actuators).gainprm[2, 0] == 200.0  # its knee Kp
    given = dataclasses.replace(EpisodeSpec(task="flat_trot"), actions=())
    assert for_policy(given, margined).actions == ()  # a spec that names its own keeps it
    (tmp_path / final).write_bytes(b"")  # a damaged checkpoint: the defaults, said
    with pytest.warns(UserWarning, match="runs with the task's defaults"):
        assert policy_module.load(str(tmp_path)).actions == {}
