"""loco_suite: perceptive quadruped locomotion with controllable pace, on MuJoCo/dm_control.

    env = loco_suite.load("a1", "flat_stand", seed=0)
"""

import os

# Headless by default: EGL renders offscreen without a display (dm_control reads this at import).
os.environ.setdefault("MUJOCO_GL", "egl")

from loco_suite import a1_tasks  # noqa: F401  (registers the A1's tasks)
from loco_suite.registry import all_tasks, load, tasks_with_tag

ALL_TASKS = all_tasks()
"""Every registered (robot, task) pair."""

__version__ = "0.1.0"
__all__ = ["ALL_TASKS", "load", "tasks_with_tag", "__version__"]
