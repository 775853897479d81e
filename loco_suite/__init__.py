"""loco_suite: perceptive quadruped locomotion with controllable pace, on MuJoCo/dm_control.

    env = loco_suite.load("a1", "flat_stand", seed=0)

The simulator is imported at the first use of `load`, `tasks_with_tag` or `ALL_TASKS`, so the
parts that run on a robot (`loco_suite.deploy`) import without MuJoCo or dm_control.
"""

import os

from loco_suite.requirements import check_versions

check_versions()  # before dm_control is imported: a clear error beats a wrong heightmap

# Headless by default: EGL renders offscreen without a display (dm_control reads this at import).
os.environ.setdefault("MUJOCO_GL", "egl")

__version__ = "0.1.0"
__all__ = ["ALL_TASKS", "load", "tasks_with_tag", "__version__"]


def __getattr__(name: str):
    """The suite's `load`, `tasks_with_tag` and `ALL_TASKS` (every registered (robot,
    task) pair), imported on first use."""
    if name in ("load", "tasks_with_tag", "ALL_TASKS"):
        from loco_suite import suite

        return suite.all_tasks() if name == "ALL_TASKS" else getattr(suite, name)
    raise AttributeError(f"module 'loco_suite' has no attribute {name!r}")
