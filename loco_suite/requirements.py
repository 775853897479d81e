"""The oldest MuJoCo and dm_control that loco_suite works with, checked at import.

pip enforces pyproject.toml's floors, but a source checkout or `--no-deps` install does not;
older releases fail or silently misread rays. `make test-floors` tests these versions.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

from loco_suite.provenance import software_versions

MIN_VERSIONS: dict[str, str] = {"mujoco": "4.0.1", "dm-control": "1.0.52"}
"""Distribution -> the oldest release the test suite passes with (pyproject.toml's floors)."""


def version_tuple(version: str) -> tuple[int, ...]:
    """The release numbers of a version string: "4.2.0" -> (4, 2, 0), "2.13.0+cpu" ->
    (2, 13, 0), "4.0.1rc1" -> (4, 0, 1) (a field's leading digits; stops at the first field
    without any)."""
    numbers = []
    for field in version.split("."):
        digits = re.match(r"\d+", field)
        if digits is None:
            break
        numbers.append(int(digits.group()))
        if digits.end() < len(field):  # "1rc1", "0+cpu": nothing after counts
            break
    return tuple(numbers)


def check_versions(installed: Mapping[str, str] | None = None,
                   minimum: Mapping[str, str] = MIN_VERSIONS) -> None:
    """Raises ImportError naming each library in `installed` (default: what is installed)
    older than its floor in `minimum`, and the upgrade that fixes it."""
    installed = software_versions(tuple(minimum)) if installed is None else installed
    old = {name: version for name, version in installed.items()
           if name in minimum and version_tuple(version) < version_tuple(minimum[name])}
    if old:
        found = ", ".join(f"{name} {version} (needs >= {minimum[name]})"
                          for name, version in old.items())
        upgrade = " ".join(f'"{name}>={minimum[name]}"' for name in old)
        raise ImportError(f"loco_suite needs newer libraries: {found}. Older releases lack "
                          f"the sensor history or read the rear heightmap wrong. Run: pip "
                          f"install --upgrade {upgrade}")
