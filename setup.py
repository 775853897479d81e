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

KERNELS = ("tasks/_hopf", "tasks/_actions", "tasks/_commands", "tasks/_observations",
           "tasks/_orientation", "tasks/_rewards", "walkers/_fan_rays", "simulation/_data_rows")
HEADERS = ["loco_suite/tasks/numpy_math.h", "loco_suite/walkers/ray_math.h"]

setup(ext_modules=[
    Extension(f"loco_suite.{kernel.replace('/', '.')}", sources=[f"loco_suite/{kernel}.c"],
              depends=HEADERS,
              extra_compile_args=["-O3", "-ffp-contract=off"])  # no fused multiply-adds
    for kernel in KERNELS
])
