"""Throughput and training-speed benchmarks (not tests): `python -m benchmarks.<name>`."""

from __future__ import annotations

import json
import os

from loco_suite.provenance import software_versions


def write_results(path: str, machine: str, **fields) -> None:
    """A benchmark's results as JSON at `path`, with the machine and the library versions."""
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w") as f:
        json.dump({"machine": machine, "software": software_versions(), **fields}, f, indent=2)
