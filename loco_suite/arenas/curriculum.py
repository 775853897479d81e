"""The paper's fixed-order terrain curriculum (pure Python; no simulator).

Paper ("Training Curriculum"): platforms and stairs of 2, 5 and 7 cm are levels 1, 2 and 3.
Training starts at level 1; after the robot has traversed up and down the terrain at its
current level, the level rises by one; each reset then picks a terrain at the current level
or lower, "proportionally sampled according to its difficulty". The paper's code weighs level
k (k = 1, 2, ... counted from 1, as the paper names them) by (k + 1)^2, so at level 3 the
levels 1, 2, 3 come with probabilities 4/29, 9/29, 16/29; it levels up after an episode that
started on the ground and ended past the obstacle, and starts 40 % of resets on top of it.

One :class:`Curriculum` lives in the training process and is shared by all sub-environments:
they ask it for (terrain, height) at reset and report each finished episode back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FIRST_LEVEL = 1
"""Levels are numbered from 1, as in the paper."""

Rng = np.random.Generator | np.random.RandomState


@dataclass(frozen=True)
class CurriculumConfig:
    """levels_m: obstacle height (m) of each level, easiest first; terrains: arena names
    drawn uniformly at each reset; start_on_platform_prob: share of resets that start on top
    of the obstacle (such episodes cannot level up: they did not climb it)."""

    levels_m: tuple[float, ...] = (0.02, 0.05, 0.07)
    terrains: tuple[str, ...] = ("platforms", "stairs")
    start_on_platform_prob: float = 0.4

    def __post_init__(self) -> None:
        levels = np.asarray(self.levels_m, dtype=float)
        if levels.size == 0 or np.any(levels <= 0) or np.any(np.diff(levels) <= 0):
            raise ValueError("levels_m must be a non-empty tuple of heights > 0 in strictly "
                             f"increasing order (got {self.levels_m!r})")
        if not self.terrains:
            raise ValueError("terrains must name at least one terrain")
        if not 0.0 <= self.start_on_platform_prob <= 1.0:
            raise ValueError("start_on_platform_prob must be in [0, 1] "
                             f"(got {self.start_on_platform_prob})")


def level_weights(level: int) -> np.ndarray:
    """Sampling probabilities of levels 1..level: proportional to (k + 1)^2."""
    k = np.arange(FIRST_LEVEL, level + 1, dtype=float)
    weights = (k + 1.0) ** 2
    return weights / weights.sum()


def crossed_obstacle(x_trajectory_m: np.ndarray, obstacle_interval: tuple[float, float]) -> bool:
    """Whether a base x trajectory went up and down an obstacle spanning [start, end] in x.

    True when it began before the obstacle's start and ended past its end.
    """
    x = np.asarray(x_trajectory_m, dtype=float)
    start, end = obstacle_interval
    if x.size == 0:
        raise ValueError("x_trajectory_m must hold at least one position")
    if not start < end:
        raise ValueError(f"obstacle_interval must be (start, end) with start < end "
                         f"(got {obstacle_interval!r})")
    return bool(x[0] < start and x[-1] > end)


class Curriculum:
    """Level state and terrain sampling of the fixed-order curriculum."""

    def __init__(self, config: CurriculumConfig = CurriculumConfig()) -> None:
        self._config = config
        self._level = FIRST_LEVEL
        self._episodes = 0
        self._crossings = 0

    @property
    def config(self) -> CurriculumConfig:
        return self._config

    @property
    def level(self) -> int:
        """Current (highest unlocked) level, from 1 to max_level."""
        return self._level

    @property
    def max_level(self) -> int:
        return len(self._config.levels_m)

    def height_m(self, level: int) -> float:
        """Obstacle height (m) of a level."""
        self._check_level(level)
        return self._config.levels_m[level - FIRST_LEVEL]

    def sample_level(self, rng: Rng) -> int:
        """A level k <= current level, with probability proportional to (k + 1)^2."""
        weights = level_weights(self._level)
        return FIRST_LEVEL + int(rng.choice(len(weights), p=weights))

    def sample(self, rng: Rng) -> tuple[str, float]:
        """(terrain name, obstacle height in m) for the next reset.

        Pass the height to the arena's ``set_difficulty``; ``level_of(height)`` gives the
        level to report with the episode's outcome.
        """
        terrain = self._config.terrains[int(rng.choice(len(self._config.terrains)))]
        return terrain, self.height_m(self.sample_level(rng))

    def level_of(self, height_m: float) -> int:
        """The level whose obstacle height is height_m (as returned by sample)."""
        matches = np.flatnonzero(np.isclose(self._config.levels_m, height_m))
        if matches.size == 0:
            raise ValueError(f"{height_m} m is not a level height {self._config.levels_m}")
        return FIRST_LEVEL + int(matches[0])

    def sample_start_on_obstacle(self, rng: Rng) -> bool:
        """Whether the next episode starts on top of the obstacle."""
        return bool(rng.uniform() < self._config.start_on_platform_prob)

    def report_episode(self, crossed_up_and_down: bool, at_level: int) -> bool:
        """Record a finished episode; return whether the level went up.

        The level rises by one (up to max_level) when the episode ran at the current level and
        the robot crossed the obstacle up and down (pass False for episodes that started on
        top). Results at lower levels, or at a level already left behind by another
        sub-environment, only count as episodes.
        """
        self._check_level(at_level)
        self._episodes += 1
        if not crossed_up_and_down or at_level != self._level:
            return False
        self._crossings += 1
        if self._level == self.max_level:
            return False
        self._level += 1
        return True

    def state_dict(self) -> dict[str, int]:
        """Everything needed to resume (for checkpoints)."""
        return {"level": self._level, "episodes": self._episodes, "crossings": self._crossings}

    def load_state_dict(self, state: dict[str, int]) -> None:
        self._check_level(int(state["level"]))
        self._level = int(state["level"])
        self._episodes = int(state["episodes"])
        self._crossings = int(state["crossings"])

    def log_dict(self) -> dict[str, float]:
        """Scalars for a training log."""
        return {
            "curriculum/level": float(self._level),
            "curriculum/max_height_m": self.height_m(self._level),
            "curriculum/episodes": float(self._episodes),
            "curriculum/crossings": float(self._crossings),
        }

    def _check_level(self, level: int) -> None:
        if not FIRST_LEVEL <= level <= self.max_level:
            raise ValueError(f"level must be in [{FIRST_LEVEL}, {self.max_level}] (got {level})")
