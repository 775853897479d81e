"""Builds loco_suite's one C extension (the package metadata is in pyproject.toml).

`loco_suite.walkers._hfield_rays` casts the heightmap's rays at height fields ~2.5x faster than
`mj_multiRay` with the same distances. It is optional: without a C compiler the install goes
on and the batch's scan calls `mj_multiRay` for height fields, as before.
"""

from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "loco_suite.walkers._hfield_rays",
    sources=["loco_suite/walkers/_hfield_rays.c"],
    extra_compile_args=["-O2", "-ffp-contract=off"],
    optional=True,
)])
