"""What a measurement records about its software and machine, and the warning when two
evaluations ran on different library versions."""

from __future__ import annotations

import mujoco
import numpy as np

from agents.evaluation.report import software_line
from agents.evaluation.targets import software_note, software_of
from loco_suite import provenance


def test_versions_are_the_installed_ones_and_missing_packages_are_left_out():
    versions = provenance.software_versions(("mujoco", "numpy", "no-such-distribution"))
    assert versions["mujoco"] == mujoco.__version__
    assert versions["numpy"] == np.__version__
    assert "no-such-distribution" not in versions
    assert versions["python"].count(".") == 2


def test_cpu_model_from_cpuinfo_else_the_platform(tmp_path):
    cpuinfo = tmp_path / "cpuinfo"
    cpuinfo.write_text("processor\t: 0\nvendor_id\t: AuthenticAMD\nmodel name\t: AMD EPYC 9B14\n")
    assert provenance.cpu_model(str(cpuinfo)) == "AMD EPYC 9B14"
    assert provenance.cpu_model(str(tmp_path / "missing"))  # falls back, never empty


def test_machine_record_and_line():
    record = provenance.provenance()
    assert record["machine"]["cores"] >= 1
    assert "SSE2" in record["machine"]["numpy_simd"].split() or record["machine"][
        "architecture"] != "x86_64"
    assert provenance.describe_machine().endswith(f"{record['machine']['cores']} cores")


def test_changed_software_names_only_shared_packages_that_differ():
    ours = {"mujoco": "4.2.0", "numpy": "2.4.6", "torch": "2.13.0"}
    theirs = {"mujoco": "4.1.0", "numpy": "2.4.6", "scipy": "1.17.1"}
    assert provenance.changed_software(ours, theirs) == {"mujoco": ("4.2.0", "4.1.0")}


def _metrics(software: dict | None) -> dict:
    meta = {"policy": "p"} if software is None else {
        "policy": "p", "provenance": {"software": software, "machine": {"cpu": "AMD EPYC"}}}
    return {"robustness": {"meta": meta, "config": {"seeds": 20}}}


def test_targets_warn_when_the_evaluations_ran_on_other_libraries():
    new, old = _metrics({"mujoco": "4.2.0"}), _metrics({"mujoco": "4.1.0"})
    assert software_of(new) == {"mujoco": "4.2.0"}
    note = software_note(new, old)
    assert "mujoco 4.2.0 (against: 4.1.0)" in note
    assert software_note(new, _metrics({"mujoco": "4.2.0"})) is None
    assert "`against` records no library versions" in software_note(new, _metrics(None))
    assert software_note(_metrics(None), _metrics(None)) is None


def test_report_line_lists_each_distinct_record_once():
    same = _metrics({"mujoco": "4.2.0"})["robustness"]
    results = {"robustness": same, "noise": same}
    assert software_line(results) == ("Measured with mujoco 4.2.0 on AMD EPYC "
                                      "(`loco_suite.provenance`).")
    assert software_line(_metrics(None)) is None
