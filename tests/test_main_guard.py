"""A script that builds a `BatchedEnv` without an `if __name__ == "__main__":` guard.

"spawn" and "forkserver" workers start by importing the main module, which builds the env
again; the parent must say so, not only "worker 1 died (exit code 1)". Each case runs a
fresh interpreter (~5 s: the workers import MuJoCo and build flat_stand).
"""

import os
import subprocess
import sys
import textwrap

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BUILD = ('BatchedEnv(TaskFactory("a1", "flat_stand"), num_envs=2, num_workers=2, '
         'start_method={method!r})')


def run_script(tmp_path, body: str) -> subprocess.CompletedProcess:
    """Runs `body`, after the imports, as a script file in `tmp_path`."""
    script = tmp_path / "user_script.py"
    script.write_text("from loco_suite.wrappers.batched import BatchedEnv, TaskFactory\n"
                      + textwrap.dedent(body))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([REPO, os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, str(script)], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=60)


@pytest.mark.parametrize("method", ["forkserver", "spawn"])
def test_missing_main_guard_is_named(tmp_path, method):
    result = run_script(tmp_path, f"env = {BUILD.format(method=method)}\n")
    assert result.returncode != 0
    error = result.stderr.strip().splitlines()[-1]
    assert error.startswith("loco_suite.wrappers.batched.WorkerError: worker ")
    assert "died while starting" in error
    assert 'has no `if __name__ == "__main__":` guard' in error
    assert f"multiprocessing's {method!r} start method" in error
    assert str(tmp_path / "user_script.py") in error


def test_guarded_script_runs(tmp_path):
    result = run_script(tmp_path, f"""
        if __name__ == "__main__":
            with {BUILD.format(method="forkserver")} as env:
                print("observations", env.observations["policy"].shape)
        """)
    assert result.returncode == 0, result.stderr
    assert "observations (2, " in result.stdout
