"""Copy a finished training run into agents/pretrained/ with a manifest.

    python -m agents.ship runs/trot --out agents/pretrained/trot [--metrics eval/metrics.json]
    python -m agents.ship --refresh agents/pretrained/trot --metrics eval/metrics.json \
        --note "why it was re-measured"

Ships the TorchScript and ONNX policies, the final checkpoint without optimiser, and
manifest.json: config, the trained task's steering, input layout and joint ranges, code
revision, samples, wall-clock, machine, library versions and evaluation metrics.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess

import torch

import loco_suite
from agents.checkpoints import latest_checkpoint, models_without_optimiser
from agents.policy import read_summary
from loco_suite.provenance import describe_machine, provenance
from loco_suite.tasks.observation_layout import input_schema

POLICY_FILES = ("policy.pt", "policy.onnx", "policy.onnx.data")


def code_revision() -> str:
    """`git describe` of this checkout ('unknown' outside git)."""
    try:
        return subprocess.run(["git", "describe", "--always", "--dirty"], capture_output=True,
                              text=True, check=True, cwd=os.path.dirname(__file__)).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


REPO_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def portable_config(run_config: dict | None) -> dict | None:
    """The run config with paths inside this checkout relative to its root (portable)."""
    if run_config is None:
        return None
    config = dict(run_config)
    path = config.get("encoder_path")
    if isinstance(path, str) and os.path.isabs(path):
        relative = os.path.relpath(path, REPO_ROOT)
        if not relative.startswith(os.pardir):
            config["encoder_path"] = relative
    return config


def _read_json(path: str) -> dict | None:
    if not os.path.exists(path):
        return None
    with open(path) as f:
        return json.load(f)


def trained_task(run_config: dict | None) -> dict:
    """The run's task as built at shipping (so a later default cannot alter how the policy is
    evaluated or deployed): steering time constant (s), input schema and joint ranges (rad);
    each None for a run without a config."""
    if not run_config or "task" not in run_config:
        return dict.fromkeys(("steering_time_constant_s", "input_schema", "joint_range_rad"))
    env = loco_suite.load("a1", run_config["task"], **(run_config.get("task_kwargs") or {}))
    try:
        config, joints = env.task.config, env.physics.bind(env.task.walker.joints)
        steering = getattr(config, "steering_time_constant_s", None)
        return {"steering_time_constant_s": None if steering is None else float(steering),
                "input_schema": input_schema(getattr(config, "rear_heightmap", False)),
                "joint_range_rad": [joints.range[:, 0].tolist(), joints.range[:, 1].tolist()]}
    finally:
        env.close()


def ship(run_dir: str, out_dir: str, metrics_path: str | None = None) -> dict:
    checkpoint_path = latest_checkpoint(run_dir)
    if checkpoint_path is None:
        raise FileNotFoundError(f"no checkpoint model_<it>.pt in {run_dir}")
    missing = [name for name in POLICY_FILES[:2] if not os.path.exists(os.path.join(run_dir, name))]
    if missing:
        raise FileNotFoundError(f"{run_dir} has no exported {missing}: finish or resume the run")
    revision = code_revision()  # before copying: the copies would make the checkout dirty
    os.makedirs(out_dir, exist_ok=True)
    for name in POLICY_FILES:
        source = os.path.join(run_dir, name)
        if os.path.exists(source):
            shutil.copy2(source, os.path.join(out_dir, name))
    checkpoint = torch.load(checkpoint_path, map_location="cpu", weights_only=False)
    slim = models_without_optimiser(checkpoint, checkpoint_path)
    torch.save(slim, os.path.join(out_dir, "checkpoint.pt"))
    summary = read_summary(run_dir)
    infos = checkpoint.get("infos") or {}
    manifest = {
        "run_dir": run_dir,
        "checkpoint_iteration": checkpoint.get("iter"),
        "config": portable_config(infos.get("run_config")),
        **trained_task(infos.get("run_config")),
        "curriculum": infos.get("curriculum"),
        "code_revision": revision,
        "samples": summary.get("samples"),
        "wall_clock_s": summary.get("wall_clock_s_total", summary.get("wall_clock_s_this_session")),
        "machine": describe_machine(),
        "provenance": provenance(),
        "export_max_abs_error": summary.get("export_max_abs_error"),
        "recipe": summary.get("recipe"),
        "training_stages": summary.get("stages"),
        "evaluation": _read_json(metrics_path) if metrics_path else None,
    }
    _write_manifest(os.path.join(out_dir, "manifest.json"), manifest)
    return manifest


def _write_manifest(path: str, manifest: dict) -> None:
    with open(path, "w") as f:
        json.dump(manifest, f, indent=2, sort_keys=True)


def refresh_evaluation(policy_dir: str, metrics_path: str, note: str) -> dict:
    """Replaces a shipped policy's manifest `evaluation` by a re-measured one, with
    `evaluation_note` saying why; returns the manifest."""
    if not note.strip():
        raise ValueError("a re-measured evaluation needs a note saying why it was re-measured")
    manifest_path = os.path.join(policy_dir, "manifest.json")
    manifest = _read_json(manifest_path)
    if manifest is None:
        raise FileNotFoundError(f"{policy_dir} has no manifest.json (ship the run first)")
    metrics = _read_json(metrics_path)
    if metrics is None:
        raise FileNotFoundError(f"no metrics.json at {metrics_path}")
    manifest["evaluation"], manifest["evaluation_note"] = metrics, note
    _write_manifest(manifest_path, manifest)
    return manifest


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run_dir", nargs="?", help="the finished training run to ship")
    parser.add_argument("--out", default=os.path.join("agents", "pretrained", "trot"))
    parser.add_argument("--metrics", default=None, help="metrics.json of agents.evaluate")
    parser.add_argument("--refresh", default=None, metavar="POLICY_DIR",
                        help="replace this shipped policy's evaluation by --metrics")
    parser.add_argument("--note", default="", help="with --refresh: why it was re-measured")
    args = parser.parse_args()
    if args.refresh is not None:
        if args.metrics is None or args.run_dir is not None:
            parser.error("--refresh takes --metrics and --note, and no run_dir")
        try:
            refresh_evaluation(args.refresh, args.metrics, args.note)
        except (OSError, ValueError) as error:
            parser.error(str(error))
        print(f"{args.refresh}/manifest.json: evaluation from {args.metrics}")
        return
    if args.run_dir is None:
        parser.error("name the run_dir to ship (or --refresh POLICY_DIR)")
    manifest = ship(args.run_dir, args.out, args.metrics)
    print(json.dumps({k: manifest[k] for k in ("checkpoint_iteration", "samples",
                                               "wall_clock_s", "code_revision")}, indent=2))


if __name__ == "__main__":
    main()
