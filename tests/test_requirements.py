"""The import-time check of MuJoCo's and dm_control's floors, and that every place that names
the floors names the same releases."""

import os
import re

import pytest

from loco_suite import provenance, requirements

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


@pytest.mark.parametrize(("version", "numbers"), [
    ("4.2.0", (4, 2, 0)), ("1.0.54", (1, 0, 54)), ("2.13.0+cpu", (2, 13, 0)),
    ("4.0.1rc1", (4, 0, 1)), ("3.17", (3, 17)), ("dev", ())])
def test_version_tuple_reads_the_release_numbers(version, numbers):
    assert requirements.version_tuple(version) == numbers


def test_the_installed_libraries_pass():
    requirements.check_versions()  # what this test suite runs on
    installed = provenance.software_versions(tuple(requirements.MIN_VERSIONS))
    assert set(requirements.MIN_VERSIONS) <= set(installed)  # both have package metadata


def test_the_floors_themselves_pass_and_newer_releases_too():
    requirements.check_versions(dict(requirements.MIN_VERSIONS))
    requirements.check_versions({"mujoco": "4.10.0", "dm-control": "1.0.100"})


def test_an_old_mujoco_is_refused_with_the_upgrade_that_fixes_it():
    """MuJoCo 3.17 runs but its rear heightmap reads no hit: refused, naming what to do."""
    with pytest.raises(ImportError) as error:
        requirements.check_versions({"mujoco": "3.17.0", "dm-control": "1.0.54"})
    message = str(error.value)
    assert "mujoco 3.17.0 (needs >= 4.0.1)" in message
    assert 'pip install --upgrade "mujoco>=4.0.1"' in message
    assert "dm-control" not in message  # only what is too old is named


def test_both_too_old_are_named_and_unknown_libraries_are_ignored():
    with pytest.raises(ImportError, match=r"mujoco 3\.6\.0.*dm-control 1\.0\.36"):
        requirements.check_versions({"mujoco": "3.6.0", "dm-control": "1.0.36", "numpy": "1.0"})


def test_pyproject_and_the_floors_constraints_name_the_same_floors():
    tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
    with open(os.path.join(ROOT, "pyproject.toml"), "rb") as f:
        dependencies = tomllib.load(f)["project"]["dependencies"]
    floors = dict(re.fullmatch(r"([\w-]+)>=([\w.]+)", d).groups() for d in dependencies)
    with open(os.path.join(ROOT, "constraints-floors.txt")) as f:
        pins = dict(line.strip().split("==") for line in f
                    if line.strip() and not line.startswith("#"))
    for name, version in requirements.MIN_VERSIONS.items():
        assert floors[name] == version
        assert pins[name] == version
    for name, version in floors.items():  # every core floor is the release tested
        assert requirements.version_tuple(pins[name])[:2] == requirements.version_tuple(version)[:2]
