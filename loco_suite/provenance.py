"""What a measurement ran on: the libraries' versions and the machine (no torch import).

Contact-rich episodes are chaotic, so results reproduce exactly only on the same software;
`provenance()` records it and `changed_software` names what differs between two records.
"""

from __future__ import annotations

import importlib.metadata
import os
import platform
from collections.abc import Mapping

PACKAGES = ("mujoco", "dm-control", "numpy", "scipy", "torch", "rsl-rl-lib", "onnxruntime",
            "gymnasium")
"""Distributions whose versions a measurement records (those installed)."""
CPUINFO_PATH = "/proc/cpuinfo"


def software_versions(packages: tuple[str, ...] = PACKAGES) -> dict[str, str]:
    """{"python": version, distribution: version} for each of `packages` that is installed."""
    versions = {"python": platform.python_version()}
    for name in packages:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return versions


def cpu_model(cpuinfo_path: str = CPUINFO_PATH) -> str:
    """The CPU's model name (Linux's /proc/cpuinfo), else `platform.processor()` or the
    architecture."""
    try:
        with open(cpuinfo_path) as f:
            for line in f:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and value.strip():
                    return value.strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict[str, object]:
    """The CPU, its architecture and core count, the OS, and numpy's vector extensions in use
    (they set the last bits of numpy's exp, sin, ...)."""
    return {"cpu": cpu_model(), "architecture": platform.machine(), "cores": os.cpu_count(),
            "system": platform.system(), "numpy_simd": numpy_simd()}


def numpy_simd() -> str:
    """numpy's CPU features found at run time, space-separated (a private table: "" where
    numpy lacks it)."""
    import numpy as np

    for module in ("_core", "core"):  # numpy 2, numpy 1
        umath = getattr(getattr(np, module, None), "_multiarray_umath", None)
        features = getattr(umath, "__cpu_features__", None)
        if isinstance(features, dict):
            return " ".join(sorted(name for name, found in features.items() if found))
    return ""


def describe_machine() -> str:
    """One line for a benchmark's table: CPU, architecture, cores."""
    info = machine()
    return f"{info['cpu']} ({info['architecture']}), {info['cores']} cores"


def provenance() -> dict[str, object]:
    """{"software": software_versions(), "machine": machine()}."""
    return {"software": software_versions(), "machine": machine()}


def changed_software(ours: Mapping[str, str], theirs: Mapping[str, str]) -> dict[str, tuple]:
    """{name: (ours, theirs)} for each package both records name with different versions."""
    return {name: (ours[name], theirs[name]) for name in ours
            if name in theirs and ours[name] != theirs[name]}
