"""Builds loco_suite's one C extension (the package metadata is in pyproject.toml).

`loco_suite.walkers._fan_rays` casts the heightmap's fans of rays for a whole batch of
sub-envs, with the same distances as `mj_multiRay`. It is optional: without a C compiler the
install goes on, and the batch casts planes and boxes with numpy and height fields with
`mj_multiRay`.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "loco_suite.walkers._fan_rays",
    sources=["loco_suite/walkers/_fan_rays.c"],
    depends=["loco_suite/walkers/ray_math.h"],
    extra_compile_args=["-O3", "-ffp-contract=off"],  # no fused multiply-adds: MuJoCo's bits
    optional=True,
)])
