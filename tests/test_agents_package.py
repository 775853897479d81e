"""The agents package's process-wide setting: OpenMP's wait policy, chosen before torch loads."""

import os
import subprocess
import sys

import pytest

PRINT_POLICY = "import os, agents, torch; print(os.environ['OMP_WAIT_POLICY'])"


@pytest.mark.parametrize(("given", "expected"), [(None, "PASSIVE"), ("ACTIVE", "ACTIVE")])
def test_importing_agents_sets_a_passive_openmp_wait_unless_the_caller_chose(
        given: str | None, expected: str) -> None:
    env = {key: value for key, value in os.environ.items() if key != "OMP_WAIT_POLICY"}
    if given is not None:
        env["OMP_WAIT_POLICY"] = given
    result = subprocess.run([sys.executable, "-c", PRINT_POLICY], env=env, capture_output=True,
                            text=True, check=True)
    assert result.stdout.strip() == expected
    assert "libgomp" not in result.stderr  # a value OpenMP accepts
