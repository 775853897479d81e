"""The paper's training task: the locomotion task on terrains chosen by the curriculum.

Paper Sec. IV-A "Training Curriculum", on a `MixedTerrain`. A batched trainer keeps the
`Curriculum` itself, drains `pop_episode_reports()` and pushes `set_curriculum_state()`.
"""

from __future__ import annotations

import numpy as np
from dm_control import mjcf

from loco_suite.arenas.mixed import MixedTerrain
from loco_suite.tasks.curriculum import Curriculum, crossed_obstacle
from loco_suite.tasks.locomotion import Locomotion, LocomotionConfig
from loco_suite.walkers.a1 import A1

EpisodeReport = tuple[bool, int, str, bool]
"""`Curriculum.report_episode`'s arguments: (crossed, level, terrain, attempted)."""


class CurriculumLocomotion(Locomotion):
    """`Locomotion` whose terrain and height come from a `Curriculum` at every reset."""

    def __init__(self, walker: A1, arena: MixedTerrain, config: LocomotionConfig,
                 curriculum: Curriculum) -> None:
        unknown = set(curriculum.config.terrains) - set(arena.terrains)
        if unknown:
            raise ValueError(f"curriculum terrains {sorted(unknown)} are not in the arena's "
                             f"{arena.terrains}")
        for terrain in curriculum.config.terrains:  # fail at build time, not mid-training
            for height_m in curriculum.config.levels_m:
                arena.check_selection(terrain, height_m)
        super().__init__(walker, arena, config)
        self.curriculum = curriculum
        self._level: int | None = None
        self._terrain = ""
        self._start_on_top = False
        self._x_start = self._x_now = 0.0
        self._reports: list[EpisodeReport] = []

    def initialize_episode(self, physics: mjcf.Physics, random_state: np.random.RandomState):
        if self._level is not None:
            self._report(self._finished_episode_crossed())
        terrain, height = self.curriculum.sample(random_state)
        self._level = self.curriculum.level_of(height)
        self._terrain = terrain
        self._arena.select(terrain, height)
        self._start_on_top = (terrain == "platforms"
                              and self.curriculum.sample_start_on_obstacle(random_state))
        super().initialize_episode(physics, random_state)
        self._x_start = self._x_now = float(self._walker.base_position(physics)[0])

    def initial_base_xy(self, random_state: np.random.RandomState) -> np.ndarray:
        if self._start_on_top:
            start, end = self._arena.obstacle_intervals_x()[0]
            return np.array([0.5 * (start + end), 0.0])
        return super().initial_base_xy(random_state)

    def note_base_position(self, base_pos: np.ndarray) -> None:
        self._x_now = float(base_pos[0])

    def _finished_episode_crossed(self) -> bool:
        if self._start_on_top:
            return False
        intervals = self._arena.obstacle_intervals_x()
        count = self.curriculum.config.obstacles_to_cross_on(self._terrain)
        last = intervals[min(count, len(intervals)) - 1]
        return crossed_obstacle(np.array([self._x_start, self._x_now]),
                                (intervals[0][0], last[1]))

    def _report(self, crossed: bool) -> None:
        report = (crossed, self._level, self._terrain, not self._start_on_top)
        self.curriculum.report_episode(*report)
        self._reports.append(report)

    @property
    def episode_level(self) -> int | None:
        """Curriculum level of the current episode."""
        return self._level

    def pop_episode_reports(self) -> list[EpisodeReport]:
        """Outcomes of the episodes finished since the last call (for a shared curriculum)."""
        reports, self._reports = self._reports, []
        return reports

    def curriculum_config(self):
        """The curriculum's config, so a trainer can build the shared curriculum."""
        return self.curriculum.config

    def set_curriculum_state(self, state: dict) -> None:
        """Adopt a shared curriculum's state (its level applies from the next reset)."""
        self.curriculum.load_state_dict(state)
