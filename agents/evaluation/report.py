"""Outputs of a run: ``results.json`` (everything, figure series included), ``metrics.json``
(the same without series: machine-readable, stable keys), ``report.md`` (tables with the
paper's numbers beside ours) and the PNG figures."""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping
from typing import Any

from agents.evaluation.paper import PAPER, VELOCITY_CLAIM

Section = Callable[[dict[str, Any]], list[str]]


def json_ready(value: Any) -> Any:
    """``value`` with NaN and infinities as None and tuples as lists (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    return value


def _fmt(value: Any, digits: int = 2, percent: bool = False) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if percent:
        return f"{100 * value:.0f} %"
    return f"{value:.{digits}f}" if isinstance(value, float) else str(value)


def markdown_table(header: list[str], rows: list[list[str]]) -> list[str]:
    """The lines of a Markdown table, then an empty line."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in rows] + [""]


def _gait(result: dict[str, Any]) -> list[str]:
    paper = _fmt(PAPER["gait_tracking"]["hamming"], 1)
    rows = [[label, _fmt(m["hamming"]), _fmt(m["hamming_fractional"]),
             " / ".join(_fmt(h) for h in m["hamming_per_foot"]),
             " / ".join(_fmt(f) for f in m["gait_frequency_hz_per_foot"]),
             _yaw_deg(m), _fmt(m["fall_rate"], percent=True), paper]
            for label, m in result["metrics"].items() if isinstance(m, dict)]
    return markdown_table(["reference", "Hamming", "fractional", "per foot FR/FL/RR/RL",
                           "measured Hz per foot", "trunk yaw deg", "falls", "paper (~)"], rows)


def _yaw_deg(metrics: dict[str, Any]) -> str:
    """Mean trunk yaw in degrees ("n/a" in results without it)."""
    yaw = metrics.get("yaw_mean_rad")
    return _fmt(None if yaw is None else math.degrees(yaw), 1)


def _velocity(result: dict[str, Any]) -> list[str]:
    rows = [[f"{m['frequency_hz']:.1f}", f"{m['speed_mps']:.1f}", _fmt(m["mean_mps"]),
             _fmt(m["std_mps"]), _fmt(m["rmse_mps"]), _yaw_deg(m),
             _fmt(m["fall_rate"], percent=True)]
            for m in result["metrics"].values() if isinstance(m, dict)]
    return [f"Paper (qualitative): {VELOCITY_CLAIM}.", ""] + markdown_table(
        ["Hz", "reference m/s", "mean m/s", "std m/s", "RMSE m/s", "trunk yaw deg", "falls"],
        rows)


def _noise(result: dict[str, Any]) -> list[str]:
    rows = []
    for label, m in result["metrics"].items():
        paper = PAPER["noise"].get(m["noise_scale"], (None, None))
        rows.append([label, _fmt(m["velocity_rmse_mps"]), _fmt(paper[0]), _fmt(m["hamming"]),
                     _fmt(m["hamming_fractional"]), _fmt(paper[1]),
                     _fmt(m["fall_rate"], percent=True)])
    return markdown_table(["noise", "velocity RMSE", "paper", "Hamming", "fractional", "paper",
                           "falls"], rows)


def _success(m: Mapping[str, Any]) -> str:
    """"95 % (76-99)": the success rate and its 95 % interval (results without one: the rate)."""
    rate = _fmt(m["success_rate"], percent=True)
    interval = m.get("success_interval")
    if not interval or any(v is None or math.isnan(v) for v in interval):
        return rate
    low, high = (round(100 * v) for v in interval)
    return f"{rate} ({low}-{high})"


def _terrain(name: str, extra: list[tuple[str, str, int]]) -> Section:
    """A per-terrain table: success (ours, paper), falls and the ``extra`` (title, key, digits)
    columns."""

    def section(result: dict[str, Any]) -> list[str]:
        rows = []
        for terrain, m in result["metrics"].items():
            paper = PAPER[name].get(terrain)
            rows.append([terrain, _success(m), _fmt(paper, percent=True),
                         _fmt(m["fall_rate"], percent=True)]
                        + [_fmt(m[key], digits) for _, key, digits in extra])
        return markdown_table(["", "success (95 % interval)", "paper", "falls"]
                              + [t for t, _, _ in extra], rows)

    return section


def _limits(result: dict[str, Any]) -> list[str]:
    rows = []
    for terrain, m in result["metrics"].items():
        limit = f"{100 * m['limit_m']:.1f} cm" + (" (whole grid passed)" if m["above_grid"]
                                                  else "")
        paper = PAPER["terrain_limits"].get(terrain)
        tried = ", ".join(f"{100 * float(h):.1f}: {100 * r:.0f} %"
                          for h, r in m["success_by_height"].items())
        rows.append([terrain, limit, f"{100 * paper:.0f} cm" if paper else "n/a", tried,
                     _first_failure(m)])
    return markdown_table(["", "largest height with >= 90 % success", "paper",
                           "success by height (cm)", "why the first failing height failed"], rows)


def _dynamics(result: dict[str, Any]) -> list[str]:
    def by_course(m: dict[str, Any]) -> str:
        return ", ".join(f"{terrain} {100 * c['success_rate']:.0f} %"
                         for terrain, c in m.get("courses", {}).items()) or "n/a"

    rows = [[case, _fmt(m["hamming"], 3), _fmt(m["velocity_rmse_mps"], 3),
             _fmt(m["fall_rate"], percent=True), _fmt(m["q_violation_rad"], 3),
             _fmt(m.get("course_success_rate"), percent=True),
             _fmt(m.get("course_fall_rate"), percent=True),
             _fmt(m.get("course_q_violation_rad"), 3), by_course(m)]
            for case, m in result["metrics"].items()]
    return markdown_table(["case", "Hamming", "velocity RMSE", "falls", "joint excursion (rad)",
                           "courses crossed", "course falls", "course joint excursion (rad)",
                           "crossed by course"], rows)


def _first_failure(limits: dict[str, Any]) -> str:
    """The failure modes at the first failing height and how far its episodes got, e.g.
    "7.5 cm: too_slow 40 %; 91 % of the obstacles crossed"."""
    height, failures = limits["first_failure_m"], limits.get("failures_by_height")
    if height is None or not failures:
        return "n/a"
    key = f"{height:.3f}"  # as success_by_height's keys, so both columns print it alike
    shares = ", ".join(f"{mode} {100 * rate:.0f} %"
                       for mode, rate in failures.get(key, {}).items() if rate > 0)
    crossed = limits.get("obstacles_crossed_by_height", {}).get(key)
    got = "" if crossed is None else f"; {100 * crossed:.0f} % of the obstacles crossed"
    trapped = limits.get("front_trapped_by_height", {}).get(key)
    if trapped:
        got += f"; {100 * trapped:.0f} % ended with a front foot caught behind one"
    return f"{100 * float(key):.1f} cm: {shares or 'none'}{got}"


SECTIONS: dict[str, tuple[str, Section]] = {
    "gait_tracking": ("Gait tracking (1.5-2.5 Hz at 0.6 m/s, flat)", _gait),
    "velocity_tracking": ("Velocity tracking (flat)", _velocity),
    "transitions": ("Gait transitions (3.0 Hz / 0.8 m/s -> 2.0 Hz / 0.4 m/s over obstacles)",
                    _terrain("transitions", [("velocity RMSE", "velocity_rmse_mps", 2),
                                             ("Hamming", "hamming", 2),
                                             ("crossing time s", "crossing_time_s", 1)])),
    "perception_ablation": ("Perception ablation (9 cm platform)",
                            _terrain("perception_ablation",
                                     [("front-foot clearance m", "approach_clearance_m", 3),
                                      ("furthest x m", "progress_x_m", 2)])),
    "robustness": ("Thrown objects (3 kg at 10 m/s before each obstacle)",
                   _terrain("robustness", [("peak push m", "peak_deviation_m", 2),
                                           ("recovered", "recovered_rate", 2),
                                           ("recovery s", "recovery_time_s", 1)])),
    "noise": ("Sensor noise (flat, 2.0 Hz / 0.6 m/s)", _noise),
    "dynamics": ("Randomised dynamics, sensors and latency (flat and four courses, 2.0 Hz / "
                 "0.6 m/s)", _dynamics),
    "terrain_limits": ("Terrain limits (2.0 Hz / 0.6 m/s)", _limits),
}


def provenance_records(results: Mapping[str, Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The distinct `loco_suite.provenance` records of the results' meta, in result order."""
    seen: list[dict[str, Any]] = []
    for result in results.values():
        record = result.get("meta", {}).get("provenance")
        if record and record not in seen:
            seen.append(record)
    return seen


def software_line(results: Mapping[str, Mapping[str, Any]]) -> str | None:
    """"Measured with ..." from the results' recorded library versions and CPU (None if none)."""
    seen = provenance_records(results)
    if not seen:
        return None
    parts = []
    for record in seen:
        software = ", ".join(f"{name} {version}" for name, version in record["software"].items())
        parts.append(f"{software} on {record['machine']['cpu']}")
    return "Measured with " + "; and with ".join(parts) + " (`loco_suite.provenance`)."


def render_report(results: dict[str, dict[str, Any]]) -> str:
    """report.md: one section per experiment (in suite order), then the hardware limits."""
    lines = ["# Evaluation report", "",
             "Metric definitions: `agents/evaluation/metrics.py`. Paper numbers from "
             "Sec. IV-V of the paper; n/a where it gives none.", ""]
    software = software_line(results)
    if software is not None:
        lines += [software, ""]
    for name, (title, section) in SECTIONS.items():
        if name not in results:
            continue
        result = results[name]
        meta = result.get("meta", {})
        lines += [f"## {title}", "",
                  f"`{name}`: policy `{meta.get('policy')}`, {result['config']['seeds']} seeds"
                  f"{' (quick)' if meta.get('quick') else ''}, "
                  f"{_fmt(meta.get('wall_s'), 0)} s. Figure: `{name}.png`.", ""]
        lines += section(result)
    rows = [[name, str(r["limits"]["episodes_ok"]) + f" / {r['limits']['episodes']}",
             _fmt(r["limits"]["q_violation_rad"], 4), _fmt(r["limits"]["qdot_violation_radps"], 2),
             _fmt(r["limits"]["tau_violation_nm"], 2)] for name, r in results.items()]
    lines += ["## Hardware limits", "",
              "Paper: joint positions, velocities and torques always within the hardware "
              "limits. Ours: joint ranges of `assets/a1.xml`, 21 rad/s, 33.5 N m, checked at "
              "the end of every control step (largest violations, 0 = within).", ""]
    lines += markdown_table(
        ["experiment", "episodes within", "angle rad", "speed rad/s", "torque N m"], rows)
    return "\n".join(lines)


def load_results(out_dir: str) -> dict[str, dict[str, Any]]:
    """The experiments already in ``out_dir/results.json`` ({} if none)."""
    path = os.path.join(out_dir, "results.json")
    if not os.path.exists(path):
        return {}
    with open(path) as f:
        return json.load(f)


def write_outputs(results: dict[str, dict[str, Any]], out_dir: str,
                  figures: Iterable[str] | None = None) -> list[str]:
    """Write results.json, metrics.json, report.md and the figures of the experiments named
    in ``figures`` (default: all of ``results``); returns the paths written."""
    from agents.evaluation.suite import EXPERIMENTS

    os.makedirs(out_dir, exist_ok=True)
    results = json_ready(results)
    paths = []
    for name, content in (
        ("results.json", results),
        ("metrics.json", {k: {key: v for key, v in r.items() if key != "series"}
                          for k, r in results.items()}),
    ):
        paths.append(os.path.join(out_dir, name))
        with open(paths[-1], "w") as f:
            json.dump(content, f, indent=1, allow_nan=False)
    paths.append(os.path.join(out_dir, "report.md"))
    with open(paths[-1], "w") as f:
        f.write(render_report(results))
    for name in results if figures is None else figures:
        paths += EXPERIMENTS[name].plot(results[name], out_dir)
    return paths
