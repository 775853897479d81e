"""The torch side of loco_suite: rsl-rl training, evaluation, export and the shipped policies.

Importing it sets OpenMP's wait policy to passive (unless the caller chose one) before torch
loads: spinning idle torch threads take cores from `BatchedEnv`'s workers (`benchmarks/NOTES.md`).
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
