"""Temporally correlated exploration noise for rsl-rl's Gaussian policy.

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


def ar1_step(previous: torch.Tensor, white: torch.Tensor, correlation: float) -> torch.Tensor:
    """One AR(1) step with unit marginal variance: rho * previous + sqrt(1 - rho^2) * white."""
    return correlation * previous + math.sqrt(1.0 - correlation**2) * white


class CorrelatedGaussianDistribution(GaussianDistribution):
    """rsl-rl's GaussianDistribution whose samples carry AR(1) noise across calls.

    `correlation` rho in [0, 1): the noise's correlation from one control step to the next
    (time constant -dt / ln rho; 0.9 at 40 Hz is 0.24 s, half a 2 Hz gait cycle). The noise
    state is per sub-env row and restarts when the batch shape changes.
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
