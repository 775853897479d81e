"""Recipes as code: the shipped policies' stages, `--recipe` end to end, resume after a stop."""

import json
import os
import subprocess
import sys

import pytest

torch = pytest.importorskip("torch")

from agents.recipes import Average, Recipe, Stage, frozen, get_recipe, recipes, thawed  # noqa: E402
from agents.recipes.run import (  # noqa: E402
    read_summary,
    run_recipe,
    seed_from_shipped,
    stage_config,
)
from agents.train import parse_args  # noqa: E402

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def manifest(policy):
    with open(os.path.join(REPO, "agents", "pretrained", policy, "manifest.json")) as f:
        return json.load(f)


@pytest.mark.parametrize("policy", ["trot", "trot_rear", "trot_rear_dr11", "trot_rear_dr12"])
def test_a_recipes_last_stage_is_the_shipped_policys_training_config(policy):
    recipe = get_recipe(policy)
    shipped = manifest(policy)
    assert recipe.ships == policy and shipped["recipe"] == policy
    config = stage_config(recipe, recipe.stages[-1])
    trained = shipped["config"]
    assert thawed(recipe.stages[-1].task_kwargs) == trained["task_kwargs"]
    assert config.iterations == trained["iterations"]
    for field in ("task", "preset", "num_steps_per_env", "distribution", "mirror_loss_coef",
                  "num_envs", "seed"):
        assert getattr(config, field) == trained[field], field
    assert config.ppo.desired_kl == trained["ppo"]["desired_kl"]
    # The manifest's structured stage list is the recipe's, stage by stage.
    assert [s["stage"] for s in shipped["training_stages"]] == [s.name for s in recipe.stages]
    assert [s["iterations"] for s in shipped["training_stages"]] == [
        s.iterations for s in recipe.stages]


def test_trot_is_trot_rears_first_eight_stages_and_fast_starts_from_scratch():
    trot, trot_rear, fast = (get_recipe(n) for n in ("trot", "trot_rear", "fast"))
    assert trot.stages == trot_rear.stages[:8]
    assert [s.name for s in trot_rear.stages if s.widen] == ["stage9", "stage12"]
    assert [s.average.iterations(s.iterations - 1)[0] for s in trot_rear.stages if s.average] == [
        10775, 11375, 12575]
    assert len(trot_rear.stages[-1].average.iterations(12950)) == 16
    assert [s.iterations for s in fast.stages] == [851, 2513, 3451]
    for stage, of_trot_rear in (("stage_b1", "stage15"), ("stage_b2", "stage17")):
        task = thawed(fast.stage(stage).task_kwargs)
        assert task["curriculum"].pop("terrain_weights") == [1.0, 2.0, 3.0, 2.0]
        reference = thawed(trot_rear.stage(of_trot_rear).task_kwargs)
        reference["curriculum"].pop("terrain_weights")
        assert task == reference
    assert set(recipes()) == {"trot", "trot_rear", "fast", "trot_rear_dr", "trot_rear_dr2",
                              "trot_rear_dr3", "trot_rear_dr8", "trot_rear_dr9",
                              "trot_rear_dr10", "trot_rear_dr11", "trot_rear_dr12"}
    for name in ("trot_rear_dr", "trot_rear_dr2"):
        assert get_recipe(name).stages[:-1] == trot_rear.stages
    assert thawed(get_recipe("trot_rear_dr2").stages[-1].task_kwargs)["actions"] == {
        "joint_limit_margin_rad": 0.01}
    dr3 = get_recipe("trot_rear_dr3")
    assert dr3.stages[:-1] == get_recipe("trot_rear_dr2").stages
    assert thawed(dr3.stages[-1].task_kwargs)["reward"]["w_joint_limit"] == 30.0
    assert thawed(dr3.stages[-1].task_kwargs)["actions"] == {"joint_limit_margin_rad": 0.05}
    assert get_recipe("trot_rear_dr8").stages[:-1] == dr3.stages
    assert thawed(get_recipe("trot_rear_dr8").stages[-1].task_kwargs)["kp_nm_per_rad"] == [
        100.0, 100.0, 200.0]
    dr9 = get_recipe("trot_rear_dr9")
    assert dr9.stages[:-1] == get_recipe("trot_rear_dr8").stages
    dr9_curriculum = thawed(dr9.stages[-1].task_kwargs)["curriculum"]
    assert (dr9_curriculum["demote_below"], dr9_curriculum["demote_window"]) == (0.1, 20)
    assert dr9_curriculum["terrain_weights"] == [1.0, 6.0, 3.0, 1.0]
    dr10 = get_recipe("trot_rear_dr10")
    assert dr10.stages[:-1] == get_recipe("trot_rear_dr8").stages
    assert thawed(dr10.stages[-1].task_kwargs)["randomization"]["nominal_fraction"] == 0.5
    dr11 = get_recipe("trot_rear_dr11")
    assert dr11.stages[:-1] == dr10.stages
    dr11_task = thawed(dr11.stages[-1].task_kwargs)
    assert (dr11_task["reward"]["w_joint_limit"], dr11_task["randomization"]["nominal_fraction"],
            dr11_task["kp_nm_per_rad"]) == (60.0, 0.5, [100.0, 100.0, 200.0])
    dr12 = get_recipe("trot_rear_dr12")
    assert dr12.stages[:-1] == dr11.stages and dr12.ships == "trot_rear_dr12"
    assert thawed(dr12.stages[-1].task_kwargs)["actions"]["joint_limit_margin_rad"] == 0.08
    assert dr12.continues == "trot_rear_dr11"


def test_bad_recipes_and_options_are_refused_with_the_valid_choices(capsys):
    valid = (r"valid recipes: \['fast', 'trot', 'trot_rear', 'trot_rear_dr', 'trot_rear_dr10',"
             r" 'trot_rear_dr11', 'trot_rear_dr12', 'trot_rear_dr2', 'trot_rear_dr3',"
             r" 'trot_rear_dr8', 'trot_rear_dr9'\]")
    with pytest.raises(ValueError, match=valid):
        get_recipe("walk")
    with pytest.raises(SystemExit):
        parse_args(["--recipe", "trot", "--iterations", "10"])
    assert "--recipe sets ['--iterations']" in capsys.readouterr().err
    with pytest.raises(ValueError, match="cumulative iterations must rise"):
        Recipe("r", "", (Stage("a", 5, frozen({}), ""), Stage("b", 3, frozen({}), "")),
               frozen({}))
    with pytest.raises(ValueError, match="selection 'average'"):
        Stage("a", 5, frozen({}), "", selection="average")
    with pytest.raises(ValueError, match="within the stage's checkpoints"):
        Average(10).iterations(4)
    with pytest.raises(ValueError, match="has no stage 'stage11'.*stage10"):
        get_recipe("trot_rear").stage("stage11")
    assert isinstance(get_recipe("trot").stages[0].task_kwargs["reward"], type(frozen({})))


def test_list_recipes_names_each_recipe_and_its_stages():
    result = subprocess.run([sys.executable, "-m", "agents.train", "--list-recipes"], cwd=REPO,
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    for name in ("trot ->", "trot_rear ->", "fast:", "stage17", "stage_b2"):
        assert name in result.stdout
    unknown = subprocess.run([sys.executable, "-m", "agents.train", "--recipe", "walk"],
                             cwd=REPO, capture_output=True, text=True, timeout=120)
    assert unknown.returncode != 0 and "valid recipes" in unknown.stderr


TINY_TRAINING = frozen({"task": "flat_trot", "preset": "fast", "num_envs": 2,
                        "num_steps_per_env": 4, "num_workers": 0, "save_interval": 1})
TINY = Recipe("tiny", "three stages of a few iterations", (
    Stage("first", 2, frozen({}), "from scratch"),
    Stage("second", 4, frozen({"rear_heightmap": True}), "widened, averaged", widen="rear",
          ppo=frozen({"desired_kl": 0.005}), selection="average", average=Average(2, 1)),
    Stage("third", 5, frozen({"rear_heightmap": True}), "from the average"),
), TINY_TRAINING)


def test_a_recipe_runs_its_stages_in_order_and_resumes_after_a_stop(tmp_path):
    log_dir = str(tmp_path / "tiny")
    stopped = TINY.until("second", "tiny", TINY.description)  # as if killed after stage 2
    run_recipe(stopped, log_dir)
    first_checkpoint = os.path.join(log_dir, "first", "model_1.pt")
    first_mtime = os.path.getmtime(first_checkpoint)
    records = run_recipe(TINY, log_dir)
    assert os.path.getmtime(first_checkpoint) == first_mtime  # finished stages are skipped
    assert [r["stage"] for r in records] == ["first", "second", "third"]
    assert [r["samples"] for r in records] == [2 * 2 * 4, 4 * 2 * 4, 5 * 2 * 4]
    assert records[1]["averaged_iterations"] == [2, 3] and records[1]["widened"] == "rear"
    widened = torch.load(os.path.join(log_dir, "second", "model_1.pt"), weights_only=False)
    assert widened["infos"]["run_config"]["task_kwargs"]["rear_heightmap"] is True
    averaged = torch.load(os.path.join(log_dir, "second_average", "model_3.pt"),
                          weights_only=False)
    assert averaged["infos"]["averaged_iterations"] == [2, 3]
    third = torch.load(os.path.join(log_dir, "third", "model_4.pt"), weights_only=False)
    assert third["infos"]["run_config"]["ppo"]["desired_kl"] == 0.01  # its own PPO settings
    assert read_summary(os.path.join(log_dir, "third"))["recipe"] == "tiny"
    assert os.path.exists(os.path.join(log_dir, "third", "policy.onnx"))
    assert run_recipe(TINY, log_dir) == records  # everything finished: nothing re-runs


def test_a_recipe_continues_its_shipped_policy_after_that_policys_stages(tmp_path):
    recipe = get_recipe("trot_rear_dr")
    folder, iterations, done = seed_from_shipped(recipe, str(tmp_path))
    shipped = manifest("trot_rear")
    assert (os.path.basename(folder), iterations, done) == ("stage17_average", 12951, 14)
    assert os.path.exists(os.path.join(folder, "model_12950.pt"))
    summary = read_summary(folder)
    assert summary["samples"] == shipped["samples"]
    assert summary["stages"] == shipped["training_stages"]
    assert seed_from_shipped(recipe, str(tmp_path)) == (folder, 12951, 14)  # idempotent
    with pytest.raises(ValueError, match="continues no shipped policy"):
        seed_from_shipped(get_recipe("fast"), str(tmp_path))
    other = Recipe("other", "", get_recipe("fast").stages, frozen({}), continues="trot_rear")
    with pytest.raises(ValueError, match="do not begin recipe other"):
        seed_from_shipped(other, str(tmp_path))
    with pytest.raises(SystemExit):
        parse_args(["--from-shipped"])
