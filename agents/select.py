"""Pick a run's best checkpoint on held-out validation episodes, not on the evaluation's.

    python -m agents.select runs/trot --every 250             # score every 250th checkpoint
    python -m agents.select runs/trot --checkpoints 5350 5600 --seeds 4
    python -m agents.select runs/trot --rank targets  # most targets met, then best score

Checkpoints of one PPO run differ a lot, so each is scored on seeds from 1000 (never the
suite's 0-19): the mean of its experiments' success rates (`terrain_limits`: one per grid
height) and which targets it meets. Scores are kept in OUT/selection.json: a selection resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from agents.checkpoints import run_checkpoints
from agents.evaluate import apply_overrides, parse_overrides
from agents.evaluation import EXPERIMENTS, run_experiments
from agents.evaluation.runner import Runner, limit_threads
from agents.evaluation.targets import targets_met
from agents.export import export_checkpoint

DEFAULT_EXPERIMENTS = ("transitions", "robustness", "gait_tracking")
RANKINGS = ("score", "targets")
"""How the best checkpoint is chosen: the highest score, or the most targets met (then score)."""
VALIDATION_FIRST_SEED = 1000
"""First held-out seed: the evaluation suite uses seeds 0-19."""


def choose_iterations(available: Sequence[int], every: int | None,
                      wanted: Sequence[int] | None) -> list[int]:
    """The iterations to score: `wanted` (each must exist), else every `every`-th, plus the last."""
    if not available:
        raise ValueError("the run has no model_<iteration>.pt checkpoints")
    if wanted:
        missing = sorted(set(wanted) - set(available))
        if missing:
            raise ValueError(f"no checkpoints for iterations {missing}; the run has "
                             f"{available[0]}..{available[-1]}")
        return sorted(set(wanted))
    if every is None or every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    chosen = {it for it in available if it % every == 0}
    chosen.add(available[-1])
    return sorted(chosen)


def success_rates(results: Mapping[str, Mapping[str, Any]]) -> dict[str, float]:
    """Every success rate the experiments report: "experiment/setting" and, per terrain
    limits height, "experiment/setting@height"."""
    rates = {}
    for name, result in results.items():
        for setting_name, setting in result["metrics"].items():
            if not isinstance(setting, Mapping):
                continue
            if "success_rate" in setting:
                rates[f"{name}/{setting_name}"] = float(setting["success_rate"])
            for height, rate in (setting.get("success_by_height") or {}).items():
                rates[f"{name}/{setting_name}@{height}"] = float(rate)
    return rates


def validation_score(results: Mapping[str, Mapping[str, Any]]) -> float:
    """Mean of every success rate of :func:`success_rates` (NaN if there is none)."""
    rates = list(success_rates(results).values())
    return float(np.mean(rates)) if rates else float("nan")


def validation_configs(names: Sequence[str], seeds: int, first_seed: int,
                       overrides: Sequence[str] = ()) -> dict[str, Any]:
    """The experiments' configs on `seeds` held-out seeds from `first_seed`, with
    `agents.evaluate`-style KEY=VALUE `overrides`."""
    unknown = sorted(set(names) - set(EXPERIMENTS))
    if unknown:
        raise ValueError(f"unknown experiments {unknown}; valid: {sorted(EXPERIMENTS)}")
    if seeds < 1:
        raise ValueError(f"seeds must be >= 1, got {seeds}")
    configs = {name: EXPERIMENTS[name].config_cls() for name in names}
    values = {**parse_overrides(overrides), "seeds": seeds, "first_seed": first_seed}
    return apply_overrides(configs, values)


def _load_selection(path: str) -> dict[str, Any]:
    if not os.path.isfile(path):
        return {"checkpoints": {}}
    try:
        with open(path) as handle:
            return json.load(handle)
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not a selection file ({error}): move it away to start "
                         f"again") from error


def _save_selection(path: str, selection: dict[str, Any]) -> None:
    tmp = path + ".tmp"
    with open(tmp, "w") as handle:
        json.dump(selection, handle, indent=1)
    os.replace(tmp, path)  # never a half-written file


def _check_rank(rank: str) -> None:
    if rank not in RANKINGS:
        raise ValueError(f"unknown rank {rank!r}; valid: {', '.join(RANKINGS)}")


def best_iteration(checkpoints: Mapping[str, Mapping[str, Any]], rank: str = "score"
                   ) -> int | None:
    """The iteration with the highest score, or with `rank="targets"` the most targets met
    and then the highest score; ties go to the later iteration. None if nothing is scored."""
    _check_rank(rank)
    scored = {int(k): v for k, v in checkpoints.items() if np.isfinite(v["score"])}
    if not scored:
        return None

    def key(it: int) -> tuple:
        entry = scored[it]
        met = sum(entry.get("targets", {}).values()) if rank == "targets" else 0
        return met, entry["score"], it

    return max(scored, key=key)


def select(run_dir: str, out_dir: str, iterations: Sequence[int], configs: Mapping[str, Any],
           workers: int | None = None, batched: bool = True, rank: str = "score"
           ) -> dict[str, Any]:
    """Scores each iteration's checkpoint (reusing saved scores of the same settings)."""
    _check_rank(rank)
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, "selection.json")
    settings = json.loads(json.dumps(  # as saved: tuples become lists
        {name: dataclasses.asdict(config) for name, config in configs.items()}))
    selection = _load_selection(path)
    if selection.get("settings") not in (None, settings):
        selection = {"checkpoints": {}}  # other experiments or seeds: start again
    selection["settings"] = settings
    checkpoints = run_checkpoints(run_dir)
    for iteration in iterations:
        key = str(iteration)
        if "targets" in selection["checkpoints"].get(key, {}):  # older files: scored again
            continue
        policy_dir = os.path.join(out_dir, f"model_{iteration}")
        export_checkpoint(checkpoints[iteration], policy_dir)
        with Runner(policy_dir, workers=workers, progress=False, batched=batched) as runner:
            results = run_experiments(configs, runner)
        selection["checkpoints"][key] = {"score": validation_score(results),
                                         "success_rates": success_rates(results),
                                         "targets": targets_met(results)}
        _save_selection(path, selection)
        print(f"model_{iteration}: score {selection['checkpoints'][key]['score']:.3f}",
              flush=True)
    selection["rank"] = rank
    selection["best_iteration"] = best_iteration(selection["checkpoints"], rank)
    _save_selection(path, selection)
    return selection


def format_table(selection: Mapping[str, Any]) -> str:
    """One row per scored checkpoint (score, targets met, success rates), then its misses."""
    rows = sorted(selection["checkpoints"].items(), key=lambda item: int(item[0]))
    if not rows:
        return "(no checkpoints scored)"
    columns = list(rows[0][1]["success_rates"])
    lines = ["iteration  score  targets  " + "  ".join(columns)]
    missed = []
    for key, entry in rows:
        rates = "  ".join(f"{entry['success_rates'].get(c, float('nan')):>{len(c)}.2f}"
                          for c in columns)
        targets = entry.get("targets", {})
        met = f"{sum(targets.values())}/{len(targets)}" if targets else "-"
        lines.append(f"{int(key):>9}  {entry['score']:.3f}  {met:>7}  {rates}")
        misses = [name for name, ok in targets.items() if not ok]
        if misses:
            missed.append(f"model_{key} misses: " + "; ".join(misses))
    return "\n".join(lines + missed)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="python -m agents.select", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", help="a training run directory (model_<iteration>.pt files)")
    parser.add_argument("--every", type=int, default=250,
                        help="score every N-th iteration's checkpoint, and the last (default 250)")
    parser.add_argument("--checkpoints", type=int, nargs="+", default=None,
                        metavar="ITERATION", help="score exactly these iterations instead")
    parser.add_argument("--experiments", nargs="+", default=list(DEFAULT_EXPERIMENTS),
                        help=f"validation experiments (default {' '.join(DEFAULT_EXPERIMENTS)})")
    parser.add_argument("--seeds", type=int, default=8, help="held-out seeds per setting")
    parser.add_argument("--first-seed", type=int, default=VALIDATION_FIRST_SEED)
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="override an experiment config field, as "
                        "agents.evaluate --set (repeatable)")
    parser.add_argument("--rank", choices=RANKINGS, default="score",
                        help="pick the best score, or the most targets met then the best score")
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument("--one-by-one", action="store_true",
                        help="step every episode alone (agents.evaluate --one-by-one)")
    parser.add_argument("--out", default=None, help="default RUN_DIR/select")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        configs = validation_configs(args.experiments, args.seeds, args.first_seed,
                                     args.overrides)
        iterations = choose_iterations(list(run_checkpoints(args.run_dir)), args.every,
                                       args.checkpoints)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"agents.select: {error}") from error
    out_dir = args.out or os.path.join(args.run_dir, "select")
    limit_threads()
    try:  # a corrupt checkpoint or selection file
        selection = select(args.run_dir, out_dir, iterations, configs, workers=args.workers,
                           batched=not args.one_by_one, rank=args.rank)
    except (ValueError, FileNotFoundError) as error:
        raise SystemExit(f"agents.select: {error}") from error
    print(format_table(selection))
    best = selection["best_iteration"]
    if best is not None:
        entry = selection["checkpoints"][str(best)]
        targets = entry.get("targets", {})
        print(f"best by {selection['rank']}: model_{best} (score {entry['score']:.3f}, targets "
              f"{sum(targets.values())} of {len(targets)} shown); "
              f"finalise it alone in a new directory with "
              f"`python -m agents.train ... --resume --iterations {best + 1}`")
    return 0


if __name__ == "__main__":
    sys.exit(main())
