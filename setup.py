"""Builds loco_suite's eight C extensions (the package metadata is in pyproject.toml).

`loco_suite.tasks._hopf` steps the CPG's oscillators of one env or a batch.
`loco_suite.tasks._actions` turns the policy's actions into PD targets.
`loco_suite.tasks._commands` computes the steering targets of all rows.
`loco_suite.tasks._observations` writes the policy observables of all rows.
`loco_suite.tasks._orientation` reads the trunk's angles and axes from its quaternions.
`loco_suite.tasks._rewards` computes each reward term over all rows in one call.
`loco_suite.walkers._fan_rays` casts the heightmap's fans of rays for a whole batch of
sub-envs, with the same distances as `mj_multiRay`. `loco_suite.simulation._data_rows` reads
and writes the same elements of every sub-env's MjData arrays in one call. Each is the one
implementation of its step, so the install needs a C compiler.
"""

from setuptools import Extension, setup

setup(ext_modules=[
    Extension(
        "loco_suite.tasks._hopf",
        sources=["loco_suite/tasks/_hopf.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: libm's bits
    ),
    Extension(
        "loco_suite.tasks._actions",
        sources=["loco_suite/tasks/_actions.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: numpy's bits
    ),
    Extension(
        "loco_suite.tasks._commands",
        sources=["loco_suite/tasks/_commands.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: numpy's bits
    ),
    Extension(
        "loco_suite.tasks._observations",
        sources=["loco_suite/tasks/_observations.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: numpy's bits
    ),
    Extension(
        "loco_suite.tasks._orientation",
        sources=["loco_suite/tasks/_orientation.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: numpy's bits
    ),
    Extension(
        "loco_suite.tasks._rewards",
        sources=["loco_suite/tasks/_rewards.c"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: numpy's bits
    ),
    Extension(
        "loco_suite.walkers._fan_rays",
        sources=["loco_suite/walkers/_fan_rays.c"],
        depends=["loco_suite/walkers/ray_math.h"],
        extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: MuJoCo's bits
    ),
    Extension(
        "loco_suite.simulation._data_rows",
        sources=["loco_suite/simulation/_data_rows.c"],
        extra_compile_args=["-O3"],
    ),
])
