"""The paper's fixed-order terrain curriculum (Sec. "Training Curriculum"; no simulator).

Levels 1-3 are 2, 5, 7 cm obstacles; a crossing at the current level raises it, and resets
draw level k <= current with weight (k + 1)^2 (the paper's code). One instance serves all envs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

FIRST_LEVEL = 1
"""Levels are numbered from 1, as in the paper."""

Rng = np.random.Generator | np.random.RandomState


@dataclass(frozen=True)
class CurriculumConfig:
    """Curriculum levels (m), terrains and start-on-top share; defaults are the paper's.

    Beyond the paper: terrain_weights, per_terrain levels, obstacles_to_cross (one or per
    terrain), and demotion after demote_window attempts crossing less than demote_below.
    """

    levels_m: tuple[float, ...] = (0.02, 0.05, 0.07)
    terrains: tuple[str, ...] = ("platforms", "stairs")
    start_on_platform_prob: float = 0.4
    terrain_weights: tuple[float, ...] | None = None
    per_terrain: bool = False
    obstacles_to_cross: int | tuple[int, ...] = 1
    demote_window: int = 0
    demote_below: float = 0.25

    def __post_init__(self) -> None:
        levels = np.asarray(self.levels_m, dtype=float)
        if levels.size == 0 or np.any(levels <= 0) or np.any(np.diff(levels) <= 0):
            raise ValueError("levels_m must be a non-empty tuple of heights > 0 in strictly "
                             f"increasing order (got {self.levels_m!r})")
        if not self.terrains:
            raise ValueError("terrains must name at least one terrain")
        if len(set(self.terrains)) != len(self.terrains):
            raise ValueError(f"terrains must not repeat a name (got {self.terrains!r}); "
                             "use terrain_weights to sample one more often")
        if not 0.0 <= self.start_on_platform_prob <= 1.0:
            raise ValueError("start_on_platform_prob must be in [0, 1] "
                             f"(got {self.start_on_platform_prob})")
        if self.terrain_weights is not None:
            weights = np.asarray(self.terrain_weights, dtype=float)
            if (weights.shape != (len(self.terrains),) or not np.all(np.isfinite(weights))
                    or np.any(weights <= 0)):
                raise ValueError(f"terrain_weights must hold one finite weight > 0 per terrain "
                                 f"{self.terrains} (got {self.terrain_weights!r})")
        counts = np.atleast_1d(np.asarray(self.obstacles_to_cross))
        if (counts.ndim != 1 or counts.size not in (1, len(self.terrains))
                or not np.issubdtype(counts.dtype, np.integer) or np.any(counts < 1)):
            raise ValueError(f"obstacles_to_cross must be an integer >= 1, or one per terrain "
                             f"{self.terrains} (got {self.obstacles_to_cross!r})")
        if self.demote_window < 0:
            raise ValueError(f"demote_window must be >= 0 (got {self.demote_window})")
        if not 0.0 <= self.demote_below <= 1.0:
            raise ValueError(f"demote_below must be in [0, 1] (got {self.demote_below})")

    def obstacles_to_cross_on(self, terrain: str) -> int:
        """How many obstacles an episode on ``terrain`` must get past to count as a crossing."""
        if terrain not in self.terrains:
            raise ValueError(f"terrain must be one of {self.terrains} (got {terrain!r})")
        counts = np.atleast_1d(self.obstacles_to_cross)
        return int(counts[0] if counts.size == 1 else counts[list(self.terrains).index(terrain)])

    def terrain_probabilities(self) -> np.ndarray:
        """Sampling probability of each terrain, in the order of ``terrains``."""
        weights = np.ones(len(self.terrains)) if self.terrain_weights is None else \
            np.asarray(self.terrain_weights, dtype=float)
        return weights / weights.sum()


def level_weights(level: int) -> np.ndarray:
    """Sampling probabilities of levels 1..level: proportional to (k + 1)^2."""
    k = np.arange(FIRST_LEVEL, level + 1, dtype=float)
    weights = (k + 1.0) ** 2
    return weights / weights.sum()


def crossed_obstacle(x_trajectory_m: np.ndarray, obstacle_interval: tuple[float, float]) -> bool:
    """Whether a base x trajectory began before the obstacle's [start, end] and ended past it."""
    x = np.asarray(x_trajectory_m, dtype=float)
    start, end = obstacle_interval
    if x.size == 0:
        raise ValueError("x_trajectory_m must hold at least one position")
    if not start < end:
        raise ValueError(f"obstacle_interval must be (start, end) with start < end "
                         f"(got {obstacle_interval!r})")
    return bool(x[0] < start and x[-1] > end)


SHARED = "all"
"""Key of the one level every terrain shares (the paper's curriculum)."""


class Curriculum:
    """Level state and terrain sampling: one shared level (the paper) or one per terrain."""

    def __init__(self, config: CurriculumConfig = CurriculumConfig()) -> None:
        self._config = config
        self._groups = config.terrains if config.per_terrain else (SHARED,)
        self._levels = dict.fromkeys(self._groups, FIRST_LEVEL)
        self._attempts = dict.fromkeys(self._groups, 0)
        self._attempt_crossings = dict.fromkeys(self._groups, 0)
        self._episodes = 0
        self._crossings = 0

    @property
    def config(self) -> CurriculumConfig:
        return self._config

    @property
    def level(self) -> int:
        """Highest unlocked level (of any terrain with ``per_terrain``), from 1 to max_level."""
        return max(self._levels.values())

    @property
    def levels(self) -> dict[str, int]:
        """Highest unlocked level of each group: one "all" entry, or one per terrain."""
        return dict(self._levels)

    def terrain_level(self, terrain: str | None) -> int:
        """Highest unlocked level of one terrain (None: the shared level)."""
        return self._levels[self._group(terrain)]

    @property
    def max_level(self) -> int:
        return len(self._config.levels_m)

    def height_m(self, level: int) -> float:
        """Obstacle height (m) of a level."""
        self._check_level(level)
        return self._config.levels_m[level - FIRST_LEVEL]

    def sample_level(self, rng: Rng, terrain: str | None = None) -> int:
        """A level k <= the current level (of ``terrain`` with ``per_terrain``), with
        probability proportional to (k + 1)^2."""
        if terrain is None and self._config.per_terrain:
            raise ValueError(f"per_terrain curricula need a terrain, one of "
                             f"{self._config.terrains}")
        weights = level_weights(self.terrain_level(terrain))
        return FIRST_LEVEL + int(rng.choice(len(weights), p=weights))

    def sample(self, rng: Rng) -> tuple[str, float]:
        """(terrain name, obstacle height in m) for the next reset; see ``level_of``."""
        terrains = self._config.terrains
        weighted = self._config.terrain_weights is not None  # uniform: the paper's draw
        terrain = terrains[int(rng.choice(len(terrains), p=self._config.terrain_probabilities()
                                          if weighted else None))]
        return terrain, self.height_m(self.sample_level(rng, terrain))

    def level_of(self, height_m: float) -> int:
        """The level whose obstacle height is height_m (as returned by sample)."""
        matches = np.flatnonzero(np.isclose(self._config.levels_m, height_m))
        if matches.size == 0:
            raise ValueError(f"{height_m} m is not a level height {self._config.levels_m}")
        return FIRST_LEVEL + int(matches[0])

    def sample_start_on_obstacle(self, rng: Rng) -> bool:
        """Whether the next episode starts on top of the obstacle."""
        return bool(rng.uniform() < self._config.start_on_platform_prob)

    def report_episode(self, crossed_up_and_down: bool, at_level: int,
                       terrain: str | None = None, attempted: bool = True) -> bool:
        """Record a finished episode; return whether its terrain's level went up.
        Only ``attempted`` episodes at the current level can promote (or, counted, demote)."""
        self._check_level(at_level)
        group = self._group(terrain)
        self._episodes += 1
        if not attempted or at_level != self._levels[group]:
            return False
        if crossed_up_and_down:
            self._crossings += 1
            if self._levels[group] < self.max_level:
                self._set_level(group, self._levels[group] + 1)
                return True
        self._count_attempt(group, crossed_up_and_down)
        return False

    def state_dict(self) -> dict:
        """Everything needed to resume (for checkpoints)."""
        state = {"level": self.level, "episodes": self._episodes, "crossings": self._crossings}
        if self._config.per_terrain or self._config.demote_window:
            state.update(levels=self.levels, attempts=dict(self._attempts),
                         attempt_crossings=dict(self._attempt_crossings))
        return state

    def load_state_dict(self, state: dict) -> None:
        """Restores a state. A shared curriculum's state sets every terrain to its level; a
        per-terrain state restored into a shared curriculum gives it the highest level."""
        levels = state.get("levels") or {SHARED: int(state["level"])}
        if set(levels) == {SHARED} and self._config.per_terrain:
            levels = dict.fromkeys(self._groups, levels[SHARED])
        elif not self._config.per_terrain:
            levels = {SHARED: max(levels.values())}
        if set(levels) != set(self._groups):
            raise ValueError(f"the state's curriculum levels {sorted(levels)} do not match this "
                             f"curriculum's {sorted(self._groups)}")
        for level in levels.values():
            self._check_level(int(level))
        self._levels = {g: int(levels[g]) for g in self._groups}
        self._attempts = {g: int(state.get("attempts", {}).get(g, 0)) for g in self._groups}
        self._attempt_crossings = {g: int(state.get("attempt_crossings", {}).get(g, 0))
                                   for g in self._groups}
        self._episodes = int(state["episodes"])
        self._crossings = int(state["crossings"])

    def log_dict(self) -> dict[str, float]:
        """Scalars for a training log."""
        log = {
            "curriculum/level": float(self.level),
            "curriculum/max_height_m": self.height_m(self.level),
            "curriculum/episodes": float(self._episodes),
            "curriculum/crossings": float(self._crossings),
        }
        if self._config.per_terrain:
            log.update({f"curriculum/level_{g}": float(k) for g, k in self._levels.items()})
        return log

    def _group(self, terrain: str | None) -> str:
        if not self._config.per_terrain:
            return SHARED
        if terrain not in self._levels:
            raise ValueError(f"terrain must be one of {self._config.terrains} (got {terrain!r})")
        return terrain

    def _set_level(self, group: str, level: int) -> None:
        self._levels[group] = level
        self._attempts[group] = self._attempt_crossings[group] = 0

    def _count_attempt(self, group: str, crossed: bool) -> None:
        """Counts an attempt at the current level; demotes after a window of few crossings."""
        window = self._config.demote_window
        if not window:
            return
        self._attempts[group] += 1
        self._attempt_crossings[group] += int(crossed)
        if self._attempts[group] < window:
            return
        rate = self._attempt_crossings[group] / self._attempts[group]
        level = self._levels[group]
        self._set_level(group, level - 1 if rate < self._config.demote_below and
                        level > FIRST_LEVEL else level)

    def _check_level(self, level: int) -> None:
        if not FIRST_LEVEL <= level <= self.max_level:
            raise ValueError(f"level must be in [{FIRST_LEVEL}, {self.max_level}] (got {level})")
