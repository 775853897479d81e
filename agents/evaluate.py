"""Command line of the evaluation suite (paper Sec. IV).

    python -m agents.evaluate all --policy agents/pretrained/trot --out runs/eval
    python -m agents.evaluate noise --policy runs/probe --seeds 5 --set noise_scales="(1, 10)"
    python -m agents.evaluate all --policy zero --quick --out /tmp/eval     # smoke test
    python -m agents.evaluate report --out runs/eval      # redraw report and figures
    python -m agents.evaluate video --policy runs/probe --task hurdles_trot --schedule

An experiment command adds its results to ``OUT/results.json`` (kept across commands) and
rewrites ``OUT/metrics.json``, ``OUT/report.md`` and the figures after each experiment.
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import os
import sys
from collections.abc import Sequence
from typing import Any

from agents.evaluation import EXPERIMENTS, EpisodeSpec, default_configs, run_experiments
from agents.evaluation.common import ExperimentConfig
from agents.evaluation.report import load_results, write_outputs
from agents.evaluation.rollout import CONTROL_DT_S, chosen_steering_s, load_policy
from agents.evaluation.runner import Runner, limit_threads
from loco_suite.provenance import provenance

DEFAULT_OUT = "runs/eval"


def parse_overrides(pairs: Sequence[str]) -> dict[str, Any]:
    """KEY=VALUE pairs; VALUE is a Python literal (3, 0.5, (1, 2), None), else a string."""
    overrides = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep:
            raise SystemExit(f"--set expects KEY=VALUE, got {pair!r}")
        try:
            overrides[key] = ast.literal_eval(value)
        except (ValueError, SyntaxError):
            overrides[key] = value
    return overrides


def apply_overrides(configs: dict[str, ExperimentConfig],
                    overrides: dict[str, Any]) -> dict[str, ExperimentConfig]:
    """Each override goes to every config that has the field; one that none has is an error."""
    fields = {name: {f.name for f in dataclasses.fields(c)} for name, c in configs.items()}
    for key in overrides:
        if not any(key in names for names in fields.values()):
            raise SystemExit(f"no selected experiment has a config field {key!r}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    return {name: dataclasses.replace(
        config, **{k: v for k, v in values.items() if k in fields[name]})
        for name, config in configs.items()}


def _experiment_parser(parent: argparse.ArgumentParser) -> None:
    parent.add_argument("--policy", required=True,
                        help="policy directory or file (policy.pt / policy.onnx), or 'zero'")
    parent.add_argument("--out", default=DEFAULT_OUT, help="output directory")
    parent.add_argument("--workers", type=int, default=None,
                        help="worker processes (default: all cores; 1 = in this process)")
    parent.add_argument("--seeds", type=int, default=None, help="seeds per setting (paper: 20)")
    parent.add_argument("--quick", action="store_true",
                        help="shrink every experiment (2 seeds, 80-step episodes, small grids)")
    parent.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override a config field (repeatable)")
    parent.add_argument("--no-progress", action="store_true", help="no progress bars")
    parent.add_argument("--one-by-one", action="store_true",
                        help="step every episode alone (default: the seeds of each setting "
                             "together as one LocomotionBatch; the same episodes, faster)")


def _video_parser(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--policy", required=True, help="policy path, or 'zero'")
    parser.add_argument("--out", default=os.path.join(DEFAULT_OUT, "video.mp4"),
                        help="output .mp4 (through imageio-ffmpeg or an ffmpeg on PATH, else "
                             "a .gif is written) or .gif")
    parser.add_argument("--task", default="flat_trot", help="registered A1 task")
    parser.add_argument("--frequency", type=float, default=2.0, help="gait frequency (Hz)")
    parser.add_argument("--speed", type=float, default=0.6, help="reference speed (m/s)")
    parser.add_argument("--schedule", action="store_true",
                        help="the paper's gait-transition schedule instead of a constant command")
    parser.add_argument("--height", type=float, default=None, help="obstacle height (m)")
    parser.add_argument("--blind", action="store_true", help="blind the heightmap")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seconds", type=float, default=10.0, help="longest rollout (s)")
    parser.add_argument("--size", default="320x240", help="camera frame WIDTHxHEIGHT (px)")
    parser.add_argument("--fps", type=float, default=20.0, help="frames per second (<= 40)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m agents.evaluate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True)
    for name in ("all", *EXPERIMENTS):
        what = "every experiment" if name == "all" else EXPERIMENTS[name].run.__doc__
        sub = commands.add_parser(name, help=(what or name).splitlines()[0])
        _experiment_parser(sub)
    report = commands.add_parser("report", help="rebuild report, metrics and figures")
    report.add_argument("--out", default=DEFAULT_OUT, help="directory with results.json")
    _video_parser(commands.add_parser("video", help="render one rollout to MP4 / GIF"))
    return parser


def steering_of_run(policy: str, overrides: dict[str, Any]) -> float:
    """The steering time constant (s) the run's episodes use (`chosen_steering_s`)."""
    from agents.policy import manifest_steering_time_constant_s

    own = None if policy == "zero" else manifest_steering_time_constant_s(policy)
    return chosen_steering_s(overrides.get("steering_time_constant_s"), own)


def run_command(args: argparse.Namespace) -> int:
    names = list(EXPERIMENTS) if args.command == "all" else [args.command]
    configs = default_configs(names, quick=args.quick)
    overrides = parse_overrides(args.overrides)
    if args.seeds is not None:
        overrides["seeds"] = args.seeds
    configs = apply_overrides(configs, overrides)
    results = load_results(args.out)
    meta = {"policy": args.policy, "quick": args.quick,
            "steering_time_constant_s": steering_of_run(args.policy, overrides),
            "provenance": provenance()}

    def save(name: str, result: dict[str, Any]) -> None:
        results[name] = result
        write_outputs(results, args.out, figures=[name])
        print(f"{name}: done in {result['meta']['wall_s']} s -> {args.out}")

    limit_threads()
    with Runner(args.policy, workers=args.workers, progress=not args.no_progress,
                batched=not args.one_by_one) as runner:
        run_experiments(configs, runner, meta=meta, on_done=save)
    print(f"report: {os.path.join(args.out, 'report.md')}")
    return 0


def video_command(args: argparse.Namespace) -> int:
    from agents.evaluation.video import RenderUnavailable, record_frames, write_video

    width, height = (int(v) for v in args.size.lower().split("x"))
    every = max(1, round(1.0 / (args.fps * CONTROL_DT_S)))
    spec = EpisodeSpec(task=args.task, seed=args.seed, frequency_hz=args.frequency,
                       speed_mps=args.speed, schedule=args.schedule, height_m=args.height,
                       perception=not args.blind, episode_steps=round(args.seconds / CONTROL_DT_S))
    limit_threads()
    try:
        frames = record_frames(spec, load_policy(args.policy), width, height, every)
    except RenderUnavailable as error:
        print(f"video skipped: {error}", file=sys.stderr)
        return 0
    path = write_video(frames, args.out, fps=1.0 / (every * CONTROL_DT_S))
    print(f"video: {path} ({len(frames)} frames)")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.command == "video":
        return video_command(args)
    if args.command == "report":
        results = load_results(args.out)
        if not results:
            raise SystemExit(f"no results.json in {args.out}")
        write_outputs(results, args.out)
        print(f"report: {os.path.join(args.out, 'report.md')}")
        return 0
    return run_command(args)


if __name__ == "__main__":
    sys.exit(main())
