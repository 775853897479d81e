"""loco_suite: perceptive quadruped locomotion with controllable pace, on MuJoCo/dm_control.

    env = loco_suite.load("a1", "flat_stand", seed=0)
"""

import os

from loco_suite.requirements import check_versions

check_versions()  # before dm_control is imported: a clear error beats a wrong heightmap

# Headless by default: EGL renders offscreen without a display (dm_control reads this at import).
os.environ.setdefault("MUJOCO_GL", "egl")

from loco_suite import a1_tasks  # noqa: E402, F401  (registers the A1's tasks)
from loco_suite.registry import all_tasks, load, tasks_with_tag  # noqa: E402

ALL_TASKS = all_tasks()
"""Every registered (robot, task) pair."""

__version__ = "0.1.0"
__all__ = ["ALL_TASKS", "load", "tasks_with_tag", "__version__"]
