"""Exploration: AR(1) noise keeps the Gaussian marginal; the bounded mean stays within its bound."""

import math

import pytest

torch = pytest.importorskip("torch")

from agents.exploration import (  # noqa: E402
    BoundedGaussianDistribution,
    CorrelatedGaussianDistribution,
    ar1_step,
)
from agents.train_config import TrainConfig  # noqa: E402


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
    assert default["class_name"] == "BetaDistribution"  # the fast preset's
    gaussian = TrainConfig.from_preset("paper").rsl_rl_cfg("r")["actor"]["distribution_cfg"]
    assert gaussian["class_name"] == "GaussianDistribution"
    correlated = TrainConfig(distribution="gaussian", noise_correlation=0.9).rsl_rl_cfg(
        "r")["actor"]["distribution_cfg"]
    assert correlated["class_name"].endswith(":CorrelatedGaussianDistribution")
    assert correlated["correlation"] == 0.9


def test_bounded_mean_is_linear_near_zero_and_never_beyond_the_bound():
    dist = BoundedGaussianDistribution(12, mean_bound=0.6, init_std=0.3)
    raw = torch.tensor([[0.01, -0.01, 0.6, -0.6, 3.0, -3.0, 100.0, -100.0, 0.0, 0.3, 1.2, -1.2]])
    dist.update(raw)
    mean = dist.mean
    assert mean[0, 0].item() == pytest.approx(0.01, rel=1e-3)  # slope 1 at 0
    assert mean[0, 2].item() == pytest.approx(0.6 * math.tanh(1.0))
    assert mean.abs().max().item() <= 0.6 + 1e-6  # float32 tanh saturates at exactly 1
    assert mean[0, 6].item() == pytest.approx(0.6)
    # The exported deterministic output is the same bounded mean.
    export = dist.as_deterministic_output_module()
    torch.testing.assert_close(export(raw), mean)
    torch.testing.assert_close(torch.jit.script(export)(raw), mean)
    # Log-probabilities are the Gaussian's about the bounded mean.
    action = torch.zeros(1, 12)
    expected = torch.distributions.Normal(mean, 0.3).log_prob(action).sum(-1)
    torch.testing.assert_close(dist.log_prob(action), expected)


def test_unbounded_mean_is_rsl_rl_s_and_bad_bounds_are_refused():
    dist = BoundedGaussianDistribution(3)
    raw = torch.tensor([[5.0, -5.0, 0.1]])
    dist.update(raw)
    torch.testing.assert_close(dist.mean, raw)
    for bad in (0.0, -0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="mean_bound"):
            BoundedGaussianDistribution(3, mean_bound=bad)
    with pytest.raises(ValueError, match="mean_bound"):
        TrainConfig(distribution="gaussian", mean_bound=-1.0)
    with pytest.raises(ValueError, match="noise_correlation"):
        TrainConfig(distribution="gaussian", noise_correlation=1.0)


def test_train_config_passes_the_mean_bound_to_either_distribution():
    bounded = TrainConfig(distribution="gaussian", mean_bound=0.6).rsl_rl_cfg(
        "r")["actor"]["distribution_cfg"]
    assert bounded["class_name"].endswith(":BoundedGaussianDistribution")
    assert bounded["mean_bound"] == 0.6
    both = TrainConfig(distribution="gaussian", mean_bound=0.6,
                       noise_correlation=0.9).rsl_rl_cfg("r")["actor"]
    assert both["distribution_cfg"]["class_name"].endswith(":CorrelatedGaussianDistribution")
    assert both["distribution_cfg"]["mean_bound"] == 0.6
    correlated = CorrelatedGaussianDistribution(2, correlation=0.5, mean_bound=0.5)
    correlated.update(torch.tensor([[10.0, -10.0]]))
    assert correlated.mean.abs().max().item() <= 0.5 + 1e-6
