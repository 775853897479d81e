"""Averaging checkpoints: the mean of a checkpoint's weights nudged both ways is that
checkpoint, normaliser stds follow the mean variance, and the result loads and exports as any
training checkpoint."""

import copy

import pytest

torch = pytest.importorskip("torch")

from agents.average import average_checkpoints, average_run, average_state_dicts  # noqa: E402
from agents.checkpoints import run_checkpoints  # noqa: E402
from agents.export import export_checkpoint  # noqa: E402

SHIPPED_CHECKPOINT = "agents/pretrained/trot_rear/checkpoint.pt"


def _state(weight: float, var: float, count: int) -> dict[str, torch.Tensor]:
    return {"mlp.0.weight": torch.full((2, 3), weight),
            "obs_normalizer._mean": torch.zeros(1, 3),
            "obs_normalizer._var": torch.full((1, 3), var),
            "obs_normalizer._std": torch.full((1, 3), var**0.5),
            "obs_normalizer.count": torch.tensor(count)}


def test_state_dicts_average_elementwise_with_std_from_the_mean_variance():
    out = average_state_dicts([_state(1.0, 1.0, 10), _state(3.0, 9.0, 30)])
    assert torch.allclose(out["mlp.0.weight"], torch.full((2, 3), 2.0))
    assert torch.allclose(out["obs_normalizer._var"], torch.full((1, 3), 5.0))
    assert torch.allclose(out["obs_normalizer._std"], torch.full((1, 3), 5.0**0.5))
    assert int(out["obs_normalizer.count"]) == 30  # not the mean of the stds (2.0)


def test_average_rejects_mismatched_or_empty_inputs():
    with pytest.raises(ValueError, match="at least one"):
        average_state_dicts([])
    other = _state(1.0, 1.0, 1)
    other["mlp.0.bias"] = torch.zeros(2)
    with pytest.raises(ValueError, match="other keys"):
        average_state_dicts([_state(1.0, 1.0, 1), other])
    wide = _state(1.0, 1.0, 1)
    wide["mlp.0.weight"] = torch.zeros(2, 4)
    with pytest.raises(ValueError, match="other shapes"):
        average_state_dicts([_state(1.0, 1.0, 1), wide])
    with pytest.raises(ValueError, match="not an rsl-rl actor-critic"):
        average_checkpoints([{"iter": 3}])


def _nudged(checkpoint: dict, sign: float, iteration: int) -> dict:
    nudged = copy.deepcopy(checkpoint)
    nudged["iter"] = iteration
    for key in ("actor_state_dict", "critic_state_dict"):
        generator = torch.Generator().manual_seed(7)
        for name, tensor in nudged[key].items():
            if name.startswith("mlp."):
                noise = torch.randn(tensor.shape, generator=generator)
                nudged[key][name] = tensor + sign * 0.01 * noise
    return nudged


def test_averaged_run_is_the_checkpoint_its_nudges_surround_and_exports(tmp_path):
    shipped = torch.load(SHIPPED_CHECKPOINT, map_location="cpu", weights_only=False)
    run = tmp_path / "run"
    run.mkdir()
    torch.save(_nudged(shipped, +1.0, 100), run / "model_100.pt")
    torch.save(_nudged(shipped, -1.0, 125), run / "model_125.pt")
    with pytest.raises(ValueError, match="no checkpoints \\[150\\]"):
        average_run(str(run), [100, 150], str(tmp_path / "avg"))

    path = average_run(str(run), [125, 100], str(tmp_path / "avg"))
    assert run_checkpoints(str(tmp_path / "avg")) == {125: path}
    averaged = torch.load(path, map_location="cpu", weights_only=False)
    assert averaged["iter"] == 125
    assert averaged["infos"]["averaged_iterations"] == [100, 125]
    assert averaged["infos"]["curriculum"] == shipped["infos"]["curriculum"]
    for key in ("actor_state_dict", "critic_state_dict"):
        for name, tensor in shipped[key].items():
            assert torch.allclose(averaged[key][name], tensor, atol=1e-6), (key, name)
    assert export_checkpoint(path, str(tmp_path / "export")) < 1e-4
