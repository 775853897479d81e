"""Correlated exploration noise: the marginal is the policy's Gaussian, the steps are AR(1)."""

import math

import pytest

torch = pytest.importorskip("torch")

from agents.exploration import CorrelatedGaussianDistribution, ar1_step  # noqa: E402
from agents.train import TrainConfig  # noqa: E402


def test_samples_keep_the_gaussian_marginal_and_the_step_correlation():
    torch.manual_seed(0)
    dist = CorrelatedGaussianDistribution(12, correlation=0.9, init_std=0.5)
    mean = torch.full((64, 12), 0.2)
    samples = []
    for _ in range(3000):
        dist.update(mean)
        samples.append(dist.sample())
    x = torch.stack(samples) - 0.2
    assert x.std().item() == pytest.approx(0.5, rel=0.05)
    lag1 = torch.corrcoef(torch.stack([x[:-1].flatten(), x[1:].flatten()]))[0, 1].item()
    assert lag1 == pytest.approx(0.9, abs=0.02)
    # Log-probabilities are the Gaussian's: PPO's ratios and KL are unchanged.
    dist.update(mean)
    action = torch.zeros(64, 12)
    expected = torch.distributions.Normal(mean, 0.5).log_prob(action).sum(-1)
    torch.testing.assert_close(dist.log_prob(action), expected)


def test_ar1_step_has_unit_variance_and_rejects_bad_correlations():
    assert ar1_step(torch.tensor(1.0), torch.tensor(0.0), 0.6).item() == pytest.approx(0.6)
    assert ar1_step(torch.tensor(0.0), torch.tensor(1.0), 0.6).item() == \
        pytest.approx(math.sqrt(1 - 0.36))
    with pytest.raises(ValueError, match="correlation"):
        CorrelatedGaussianDistribution(12, correlation=1.0)


def test_train_config_selects_the_distribution():
    default = TrainConfig().rsl_rl_cfg("r")["actor"]["distribution_cfg"]
    assert default["class_name"] == "GaussianDistribution"
    correlated = TrainConfig(noise_correlation=0.9).rsl_rl_cfg("r")["actor"]["distribution_cfg"]
    assert correlated["class_name"].endswith(":CorrelatedGaussianDistribution")
    assert correlated["correlation"] == 0.9
