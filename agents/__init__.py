"""The torch side of loco_suite: rsl-rl training, evaluation, export and the shipped policies.

Importing the package first sets OpenMP's wait policy to passive, unless the caller chose one,
before torch loads its OpenMP runtime (which reads it once, at load). With the default, torch's
idle threads spin for milliseconds after every policy call and take a core from `BatchedEnv`'s
workers: on 2 cores the training recipe's stepping took 1.05 s per PPO iteration instead of
0.73 s (`benchmarks/NOTES.md`, 2026-12-19). Set `OMP_WAIT_POLICY=ACTIVE` to keep the spinning.
"""

import os

os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
