"""What `pip install` ships: every data file the packages read (the A1's MJCF, the shipped
policies) is matched by pyproject.toml's package-data, as setuptools globs it."""

import glob
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
CODE_SUFFIXES = (".py", ".pyc", ".so", ".c", ".h")
"""Python sources and compiled or C extension files: shipped by other rules than package-data."""


def data_files(package: str) -> set[str]:
    """Every file under `package` that is not code, relative to it."""
    found = set()
    top = os.path.join(ROOT, package)
    for directory, subdirectories, files in os.walk(top):
        subdirectories[:] = [d for d in subdirectories if d != "__pycache__"]
        found |= {os.path.relpath(os.path.join(directory, f), top) for f in files
                  if not f.endswith(CODE_SUFFIXES)}
    return found


def test_package_data_ships_every_data_file():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        package_data = tomllib.load(f)["tool"]["setuptools"]["package-data"]
    assert {"agents", "loco_suite"} <= set(package_data)
    for package, patterns in package_data.items():
        top = os.path.join(ROOT, package)
        shipped = {os.path.relpath(path, top) for pattern in patterns
                   for path in glob.glob(os.path.join(top, pattern)) if os.path.isfile(path)}
        missing = sorted(data_files(package) - shipped)
        assert not missing, f"{package}: not in pyproject.toml's package-data: {missing}"
    assert "pretrained/trot_rear/policy.onnx" in data_files("agents")  # the check sees them
