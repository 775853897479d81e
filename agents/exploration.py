"""Exploration for rsl-rl's Gaussian policy: a bounded mean and temporally correlated noise.

Bounded mean: the environment clips actions to +-0.5 rad (the paper's action clip). An
unbounded Gaussian mean drifts far past it (the first shipped policy, 2026-12-14, had 82 % of
its outputs beyond the clip), where the applied action no longer depends on the mean or on the
noise, so the gait becomes bang-bang and its stride, and so its speed, cannot be modulated. With
`mean_bound` B the mean is B tanh(mlp_output / B): linear near 0, never beyond +-B.

Correlated noise:
The paper trains with gSDE, whose exploration noise stays consistent over many control steps.
White per-step noise, after the 4 Hz action filter, averages out within a gait cycle, so a
policy rarely tries a sustained change such as shorter strides, and the speed command is
learned slowly. Here the noise is AR(1): eps_t = rho eps_{t-1} + sqrt(1 - rho^2) xi_t with
xi_t ~ N(0, 1). Every action's marginal is still N(mean, std^2), so log-probabilities, entropy
and KL are rsl-rl's Gaussian ones; only the sampling differs, and deterministic (exported)
policies are unaffected.
"""

from __future__ import annotations

import math

import torch
from rsl_rl.modules.distribution import GaussianDistribution
from torch import nn


def ar1_step(previous: torch.Tensor, white: torch.Tensor, correlation: float) -> torch.Tensor:
    """One AR(1) step with unit marginal variance: rho * previous + sqrt(1 - rho^2) * white."""
    return correlation * previous + math.sqrt(1.0 - correlation**2) * white


def bounded_mean(mlp_output: torch.Tensor, bound: float) -> torch.Tensor:
    """Soft bound B tanh(x / B): slope 1 at 0, |output| < B."""
    return bound * torch.tanh(mlp_output / bound)


class BoundedMean(nn.Module):
    """Export-friendly deterministic output: the bounded mean of the MLP output."""

    def __init__(self, bound: float) -> None:
        super().__init__()
        self.bound = bound

    def forward(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return bounded_mean(mlp_output, self.bound)


class BoundedGaussianDistribution(GaussianDistribution):
    """rsl-rl's GaussianDistribution whose mean is `mean_bound` tanh(mlp_output / mean_bound).

    `mean_bound` (same units as the actions, rad here) > 0, or None for rsl-rl's unbounded mean.
    Log-probabilities, entropy and KL are the Gaussian's about the bounded mean.
    """

    def __init__(self, output_dim: int, mean_bound: float | None = None, **kwargs) -> None:
        if mean_bound is not None and not (math.isfinite(mean_bound) and mean_bound > 0.0):
            raise ValueError(f"mean_bound must be finite and > 0 (or None), got {mean_bound}")
        super().__init__(output_dim, **kwargs)
        self.mean_bound = mean_bound

    def _mean(self, mlp_output: torch.Tensor) -> torch.Tensor:
        if self.mean_bound is None:
            return mlp_output
        return bounded_mean(mlp_output, self.mean_bound)

    def update(self, mlp_output: torch.Tensor) -> None:
        super().update(self._mean(mlp_output))

    def deterministic_output(self, mlp_output: torch.Tensor) -> torch.Tensor:
        return self._mean(mlp_output)

    def as_deterministic_output_module(self) -> nn.Module:
        if self.mean_bound is None:
            return super().as_deterministic_output_module()
        return BoundedMean(self.mean_bound)


class CorrelatedGaussianDistribution(BoundedGaussianDistribution):
    """rsl-rl's GaussianDistribution whose samples carry AR(1) noise across calls.

    `correlation` rho in [0, 1): the noise's correlation from one control step to the next
    (time constant -dt / ln rho; 0.9 at 40 Hz is 0.24 s, half a 2 Hz gait cycle). The noise
    state is per sub-env row and restarts when the batch shape changes. `mean_bound` as in
    `BoundedGaussianDistribution`.
    """

    def __init__(self, output_dim: int, correlation: float = 0.9, **kwargs) -> None:
        if not 0.0 <= correlation < 1.0:
            raise ValueError(f"correlation must be in [0, 1), got {correlation}")
        super().__init__(output_dim, **kwargs)
        self.correlation = correlation
        self._noise: torch.Tensor | None = None

    def sample(self) -> torch.Tensor:
        mean, std = self.mean, self.std
        white = torch.randn_like(mean)
        if self._noise is None or self._noise.shape != mean.shape:
            self._noise = white
        else:
            self._noise = ar1_step(self._noise, white, self.correlation)
        return mean + std * self._noise
