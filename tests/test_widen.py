"""Widening a checkpoint for the rear heightmap: the widened policy acts as the one it came
from (the shipped policy's front-heightmap part), whatever the rear readings, and exports for
envs that observe them."""

import copy

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import loco_suite  # noqa: E402
from agents.evaluation import EpisodeSpec, Runner  # noqa: E402
from agents.export import export_checkpoint  # noqa: E402
from agents.observation_groups import POLICY_HEIGHTMAP_START  # noqa: E402
from agents.policy import load  # noqa: E402
from agents.widen import (  # noqa: E402
    grid_new_positions,
    widen_checkpoint,
    widen_rear_grid,
    widen_state_dict,
)
from loco_suite.tasks.observations import policy_observation  # noqa: E402
from loco_suite.walkers.ray_grid import BODY_RAY_GRID, REAR_RAY_GRID  # noqa: E402

SHIPPED = "agents/pretrained/trot"


def _front_only(checkpoint: dict) -> dict:
    """The checkpoint without its rear-heightmap inputs, if it has them (the inverse of
    widening: a 268-input policy whatever the shipped one takes)."""
    task_kwargs = checkpoint["infos"]["run_config"]["task_kwargs"]
    if not task_kwargs.get("rear_heightmap"):
        return checkpoint
    def keep(tensor: torch.Tensor) -> torch.Tensor:
        start, end = POLICY_HEIGHTMAP_START, POLICY_HEIGHTMAP_START + REAR_RAY_GRID.num_rays
        return torch.cat([tensor[..., :start], tensor[..., end:]], dim=-1)

    front = copy.deepcopy(checkpoint)
    for key in ("actor_state_dict", "critic_state_dict"):
        state = front[key]
        for name in ("mlp.0.weight", "obs_normalizer._mean", "obs_normalizer._var",
                     "obs_normalizer._std"):
            state[name] = keep(state[name])
    del front["infos"]["run_config"]["task_kwargs"]["rear_heightmap"]
    return front


def test_widened_policy_ignores_the_rear_readings(tmp_path):
    shipped = torch.load(f"{SHIPPED}/checkpoint.pt", map_location="cpu", weights_only=False)
    checkpoint = _front_only(shipped)
    assert checkpoint["actor_state_dict"]["mlp.0.weight"].shape == (256, 108)
    torch.save(checkpoint, tmp_path / "front.pt")
    assert export_checkpoint(str(tmp_path / "front.pt"), str(tmp_path / "front")) < 1e-4
    widened = widen_checkpoint(checkpoint)
    assert widened["actor_state_dict"]["mlp.0.weight"].shape == (256, 108 + 64)
    assert widened["critic_state_dict"]["obs_normalizer._mean"].shape == (1, 121 + 64)
    assert widened["infos"]["run_config"]["task_kwargs"]["rear_heightmap"] is True
    assert "rear_heightmap" not in checkpoint["infos"]["run_config"]["task_kwargs"]
    path = tmp_path / "model_7250.pt"
    torch.save(widened, path)
    assert export_checkpoint(str(path), str(tmp_path / "export")) < 1e-4
    rear, front = load(str(tmp_path / "export")), load(str(tmp_path / "front"))
    assert rear.observes_rear_heightmap and not front.observes_rear_heightmap
    env = loco_suite.load("a1", "hurdles_trot", seed=3, rear_heightmap=True)
    observation = env.reset().observation
    vector = policy_observation(observation)
    assert vector.shape == (332,)
    rng = np.random.default_rng(0)
    for rear_readings in (vector[268:], rng.uniform(0.1, 0.5, 64)):
        np.testing.assert_allclose(rear.vector(np.concatenate([vector[:268], rear_readings])),
                                   front.vector(vector[:268]), atol=1e-5)
    with pytest.raises(ValueError, match="rear_heightmap=True"):
        rear.vector(vector[:268])
    # the evaluation turns the rear grid on for it, batched and one by one
    specs = [EpisodeSpec(task="hurdles_trot", height_m=0.05, seed=s, episode_steps=40)
             for s in range(2)]
    for batched in (True, False):
        with Runner(str(tmp_path / "export"), workers=1, progress=False,
                    batched=batched) as runner:
            traces = runner.run(specs)
        assert all(t.spec.rear_heightmap and t.steps == 40 and not t.fell for t in traces)
        assert all(t.x[-1] > 0.3 for t in traces)  # it walks: 1 s at 0.6 m/s after a stand


def test_widen_rejects_bad_arguments():
    state = {"mlp.0.weight": torch.zeros(4, 3)}
    with pytest.raises(ValueError, match="insert_at"):
        widen_state_dict(state, insert_at=5, count=2, mean=0.0, std=1.0)
    with pytest.raises(ValueError, match="count"):
        widen_state_dict(state, insert_at=1, count=0, mean=0.0, std=1.0)
    with pytest.raises(ValueError, match="actor_state_dict"):
        widen_checkpoint({"critic_state_dict": state})
    rear = {"actor_state_dict": state, "critic_state_dict": state,
            "infos": {"run_config": {"task_kwargs": {"rear_heightmap": True}}}}
    with pytest.raises(ValueError, match="already"):  # a second rear grid: a 396-input policy
        widen_checkpoint(rear)


def test_rear_policy_carried_to_the_body_grid_acts_as_before(tmp_path):
    # the new cells are columns 8-13 of each of the 8 rows
    np.testing.assert_array_equal(grid_new_positions(REAR_RAY_GRID, BODY_RAY_GRID),
                                  (np.arange(8)[:, None] * 14 + np.arange(8, 14)).ravel())
    # a rear_heightmap=True policy: the shipped front-only one with random rear weights
    front = _front_only(torch.load(f"{SHIPPED}/checkpoint.pt", map_location="cpu",
                                   weights_only=False))
    hips = widen_checkpoint(front)
    generator = torch.Generator().manual_seed(0)
    for key in ("actor_state_dict", "critic_state_dict"):
        weight = hips[key]["mlp.0.weight"]
        rear_columns = slice(POLICY_HEIGHTMAP_START, POLICY_HEIGHTMAP_START + 64)
        weight[:, rear_columns] = 0.1 * torch.randn(weight[:, rear_columns].shape,
                                                    generator=generator)
    torch.save(hips, tmp_path / "hips.pt")
    assert export_checkpoint(str(tmp_path / "hips.pt"), str(tmp_path / "hips")) < 1e-4
    widened = widen_rear_grid(hips, "body")
    assert widened["actor_state_dict"]["mlp.0.weight"].shape == (256, 108 + 112)
    assert widened["infos"]["run_config"]["task_kwargs"]["rear_heightmap"] == "body"
    assert hips["infos"]["run_config"]["task_kwargs"]["rear_heightmap"] is True
    torch.save(widened, tmp_path / "model_9000.pt")
    assert export_checkpoint(str(tmp_path / "model_9000.pt"), str(tmp_path / "body")) < 1e-4
    body, rear = load(str(tmp_path / "body")), load(str(tmp_path / "hips"))
    assert body.rear_heightmap == "body" and body.input_size == 380
    env = loco_suite.load("a1", "hurdles_trot", seed=3, rear_heightmap="body")
    vector = policy_observation(env.reset().observation)
    assert vector.shape == (380,)
    cells = vector[268:].reshape(8, 14)
    rng = np.random.default_rng(0)
    for new_cells in (cells[:, 8:], rng.uniform(0.1, 0.5, (8, 6))):
        wide = np.concatenate([vector[:268], np.hstack([cells[:, :8], new_cells]).ravel()])
        np.testing.assert_allclose(body.vector(wide),
                                   rear.vector(np.concatenate([vector[:268],
                                                               cells[:, :8].ravel()])),
                                   atol=1e-5)
    with pytest.raises(ValueError, match="rear_heightmap='body'"):
        body.vector(vector[:332])
    spec = EpisodeSpec(task="hurdles_trot", height_m=0.05, seed=0, episode_steps=40)
    with Runner(str(tmp_path / "body"), workers=1, progress=False) as runner:
        (trace,) = runner.run([spec])
    assert trace.spec.rear_heightmap == "body" and not trace.fell and trace.x[-1] > 0.3
    with pytest.raises(ValueError, match="trained with rear_heightmap=False"):
        widen_rear_grid(front, "body")
    with pytest.raises(ValueError, match="grid_name must be one of"):
        widen_rear_grid(hips, "hips")
