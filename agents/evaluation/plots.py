"""PNG figures of each experiment, drawn from its result dict (Agg backend, paper-like style:
serif fonts, small panels, obstacles shaded grey). Each ``plot_*(result, out_dir)`` returns the
paths it wrote."""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from agents.evaluation.common import velocity_cell_label  # noqa: E402
from agents.evaluation.paper import PAPER  # noqa: E402
from loco_suite.walkers.a1 import LEG_NAMES  # noqa: E402

STYLE = {
    "font.family": "serif", "font.size": 8, "axes.titlesize": 8, "axes.labelsize": 8,
    "legend.fontsize": 7, "xtick.labelsize": 7, "ytick.labelsize": 7, "axes.grid": True,
    "grid.alpha": 0.3, "savefig.dpi": 200, "savefig.bbox": "tight",
}


def _two_decimals(value: float | None) -> str:
    """A metric for a figure title: two decimals, "n/a" when undefined (None or NaN)."""
    return "n/a" if value is None or value != value else f"{value:.2f}"


def _figure(draw: Callable[[dict[str, Any]], plt.Figure]) -> Callable[[dict[str, Any], str], list]:
    """``plot_NAME(result, out_dir)`` from ``draw(result) -> figure``: drawn in STYLE, laid out,
    saved as out_dir/NAME.png."""
    @functools.wraps(draw)
    def plot(result: dict[str, Any], out_dir: str) -> list[str]:
        with plt.rc_context(STYLE):
            fig = draw(result)
            fig.tight_layout()
            os.makedirs(out_dir, exist_ok=True)
            path = os.path.join(out_dir, draw.__name__.removeprefix("plot_") + ".png")
            fig.savefig(path)
            plt.close(fig)
        return [path]
    return plot


def _shade_obstacles(ax: plt.Axes, intervals: list[list[float]]) -> None:
    for start, end in intervals:
        ax.axvspan(start, end, color="0.85", zorder=0, lw=0)


def _contact_diagram(ax: plt.Axes, x: np.ndarray, contacts: list[list[float]]) -> None:
    """Stance as black bars, one row per foot (FR at the top)."""
    for j, contact in enumerate(contacts):
        row = len(contacts) - 1 - j
        ax.fill_between(x, row - 0.4, row + 0.4, where=np.asarray(contact) > 0, step="post",
                        color="k", lw=0)
    ax.set_yticks(range(len(contacts)), LEG_NAMES[:len(contacts)][::-1])
    ax.grid(False)


@_figure
def plot_gait_tracking(result: dict[str, Any]) -> plt.Figure:
    """Front-right contact phases against the reference, one row per frequency."""
    series = result["series"]
    fig, axes = plt.subplots(len(series), 1, figsize=(3.5, 1.1 * len(series) + 0.4),
                             squeeze=False, sharex=False)
    for ax, (label, s) in zip(axes[:, 0], series.items(), strict=True):
        t = np.asarray(s["t_s"])
        ax.fill_between(t, -1, s["ref"], step="post", color="tab:blue", alpha=0.25,
                        lw=0, label="reference")
        ax.step(t, s["contact"], where="post", color="k", lw=0.8, label="measured")
        ax.plot(t, 2 * np.asarray(s["ground_fraction"]) - 1, color="tab:orange", lw=0.6,
                alpha=0.8, label="fractional")
        ham = result["metrics"][label]["hamming_per_foot"]
        ax.set_title(f"{label}: Hamming " + ", ".join(
            f"{f} {_two_decimals(h)}" for f, h in zip(LEG_NAMES, ham, strict=True)))
        ax.set_yticks([-1, 1], ["swing", "stance"])
        ax.set_ylim(-1.2, 1.2)
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(loc="upper right", ncol=3, framealpha=0.8)
    return fig


@_figure
def plot_velocity_tracking(result: dict[str, Any]) -> plt.Figure:
    """Box plots (whiskers 5-95 %) of measured forward velocity per commanded speed."""
    config = result["config"]
    freqs, speeds = config["frequencies_hz"], config["speeds_mps"]
    fig, axes = plt.subplots(1, len(freqs), figsize=(1.8 * len(freqs), 2.0),
                             sharey=True, squeeze=False)
    for ax, f in zip(axes[0], freqs, strict=True):
        stats, positions = [], []
        for i, v in enumerate(speeds):
            cell = result["metrics"][velocity_cell_label(f, v)]
            if cell["mean_mps"] is None or cell["mean_mps"] != cell["mean_mps"]:
                continue  # no episode lasted past the settling time
            p05, p25, p50, p75, p95 = cell["percentiles_mps"]
            stats.append({"whislo": p05, "q1": p25, "med": p50, "q3": p75, "whishi": p95,
                          "mean": cell["mean_mps"], "fliers": [], "label": f"{v:.1f}"})
            positions.append(i)
        if stats:
            ax.bxp(stats, positions=positions, showfliers=False, showmeans=True,
                   widths=0.5, meanprops={"marker": ".", "markersize": 4})
        ax.plot(range(len(speeds)), speeds, "r_", ms=14, mew=1.5, label="reference")
        ax.set_xticks(range(len(speeds)), [f"{v:.1f}" for v in speeds])
        ax.set_title(f"{f:.1f} Hz")
        ax.set_xlabel("reference (m/s)")
    axes[0, 0].set_ylabel("forward velocity (m/s)")
    axes[0, 0].legend(loc="upper left")
    return fig


@_figure
def plot_transitions(result: dict[str, Any]) -> plt.Figure:
    """Per terrain: forward velocity over x (every seed) and the first seed's contacts."""
    series = result["series"]
    fig, axes = plt.subplots(2, len(series), figsize=(3.2 * len(series), 3.0),
                             squeeze=False, gridspec_kw={"height_ratios": [2, 1]})
    for col, (name, s) in enumerate(series.items()):
        top, bottom = axes[0, col], axes[1, col]
        _shade_obstacles(top, s["obstacle_intervals"])
        for x, vx in zip(s["x"], s["vx"], strict=True):
            top.plot(x, vx, color="tab:blue", lw=0.5, alpha=0.4)
        top.plot(s["x"][0], s["speed_cmd"], "r--", lw=1.0, label="reference")
        rate = result["metrics"][name]["success_rate"]
        top.set_title(f"{name} (success {100 * rate:.0f} %)")
        top.set_ylabel("velocity (m/s)")
        _shade_obstacles(bottom, s["obstacle_intervals"])
        _contact_diagram(bottom, np.asarray(s["x"][0]), s["contact"])
        bottom.set_xlabel("x (m)")
        bottom.set_xlim(top.get_xlim())
    axes[0, 0].legend(loc="lower left")
    return fig


@_figure
def plot_perception_ablation(result: dict[str, Any]) -> plt.Figure:
    """Front-right foot height over x with and without the heightmap, over the platform."""
    series = result["series"]
    variants = list(result["metrics"])
    fig, ax = plt.subplots(figsize=(3.5, 1.8))
    for start, end in series["obstacle_intervals"]:
        ax.fill_between([start, end], 0, series["height_m"], color="0.7", lw=0, label="platform")
    for name in variants:
        rate = result["metrics"][name]["success_rate"]
        ax.plot(series[name]["foot_x"], series[name]["foot_z"], lw=0.8,
                label=f"{name} ({100 * rate:.0f} %)")
    ax.set_xlabel("FR foot x (m)")
    ax.set_ylabel("FR foot z (m)")
    ax.legend(loc="upper left")
    return fig


@_figure
def plot_robustness(result: dict[str, Any]) -> plt.Figure:
    """Lateral position over x per terrain with the impacts (arrows: direction of the push),
    and the success rates beside the paper's."""
    series = result["series"]
    fig, axes = plt.subplots(1, len(series) + 1, figsize=(2.6 * (len(series) + 1), 2.0),
                             squeeze=False)
    for ax, (name, s) in zip(axes[0], series.items(), strict=False):
        _shade_obstacles(ax, s["obstacle_intervals"])
        for x, y, launches in zip(s["x"], s["y"], s["launch_steps"], strict=True):
            ax.plot(x, y, color="tab:blue", lw=0.5, alpha=0.5)
            for k in launches:
                if k < len(x):
                    push = np.sign(y[min(k + 8, len(y) - 1)] - y[k]) or 1.0
                    ax.annotate("", (x[k], y[k]), (x[k], y[k] - 0.25 * push),
                                arrowprops={"arrowstyle": "->", "color": "k", "lw": 0.7})
        ax.axhline(0.0, color="r", ls="--", lw=0.8)
        ax.set_title(name)
        ax.set_xlabel("x (m)")
    axes[0, 0].set_ylabel("y (m)")
    bar = axes[0, -1]
    names = list(series)
    ours = [100 * result["metrics"][n]["success_rate"] for n in names]
    paper = [100 * PAPER["robustness"].get(n, np.nan) for n in names]
    pos = np.arange(len(names))
    bar.bar(pos - 0.2, ours, 0.4, label="ours")
    bar.bar(pos + 0.2, paper, 0.4, label="paper", color="0.6")
    bar.set_xticks(pos, names)
    bar.set_ylabel("success (%)")
    bar.set_ylim(0, 105)
    bar.legend(loc="lower right")
    return fig


@_figure
def plot_noise(result: dict[str, Any]) -> plt.Figure:
    """Velocity RMSE and Hamming similarity against the noise level, ours and the paper's."""
    levels = list(result["metrics"].values())
    scales = [m["noise_scale"] for m in levels]
    paper = PAPER["noise"]
    fig, axes = plt.subplots(1, 2, figsize=(3.5, 1.7))
    for ax, key, col, label in ((axes[0], "velocity_rmse_mps", 0, "velocity RMSE (m/s)"),
                                (axes[1], "hamming", 1, "Hamming similarity")):
        ax.plot(scales, [m[key] for m in levels], "o-", ms=3, label="ours")
        ax.plot(list(paper), [v[col] for v in paper.values()], "s--", ms=3, color="0.5",
                label="paper")
        ax.set_xscale("log")
        ax.set_xlabel("noise (x nominal)")
        ax.set_ylabel(label)
    axes[0].legend()
    return fig


@_figure
def plot_dynamics(result: dict[str, Any]) -> plt.Figure:
    """Hamming similarity and velocity RMSE of each randomisation case, nominal dashed."""
    metrics = result["metrics"]
    cases = list(metrics)
    fig, axes = plt.subplots(1, 2, figsize=(7.0, 0.18 * len(cases) + 0.8), sharey=True)
    for ax, key, label in ((axes[0], "hamming", "Hamming similarity"),
                           (axes[1], "velocity_rmse_mps", "velocity RMSE (m/s)")):
        ax.barh(range(len(cases)), [metrics[c][key] for c in cases], height=0.6)
        if "nominal" in metrics:
            ax.axvline(metrics["nominal"][key], color="0.4", ls="--", lw=0.6)
        ax.set_xlabel(label)
    axes[0].set_yticks(range(len(cases)), cases)
    axes[0].invert_yaxis()
    return fig


@_figure
def plot_terrain_limits(result: dict[str, Any]) -> plt.Figure:
    """Success rate against obstacle height per terrain, the threshold and the paper's limit."""
    metrics = result["metrics"]
    fig, axes = plt.subplots(1, len(metrics), figsize=(1.8 * len(metrics), 1.8),
                             sharey=True, squeeze=False)
    for ax, (name, m) in zip(axes[0], metrics.items(), strict=True):
        heights = [100 * float(h) for h in m["success_by_height"]]
        ax.plot(heights, [100 * r for r in m["success_by_height"].values()], "o", ms=3)
        ax.axhline(100 * result["config"]["success_threshold"], color="r", ls=":", lw=0.8)
        ax.axvline(100 * m["limit_m"], color="tab:blue", lw=0.8, label="ours")
        if name in PAPER["terrain_limits"]:
            ax.axvline(100 * PAPER["terrain_limits"][name], color="0.5", ls="--", lw=0.8,
                       label="paper")
        ax.set_title(name)
        ax.set_xlabel("height (cm)")
    axes[0, 0].set_ylabel("success (%)")
    axes[0, 0].set_ylim(-5, 105)
    axes[0, 0].legend(loc="lower left")
    return fig
