"""`make demo`: the shipped policy on `stairs_trot` with the paper's scheduled gait transition.

3.0 Hz / 0.8 m/s on flat ground down to 2.0 Hz / 0.4 m/s over each flight of stairs (paper
Sec. IV); prints the metrics and writes the plot, metrics.json and a video (MP4, else GIF).
Without a shipped policy it runs the `flat_stand` demo.

    python -m agents.demo [--policy agents/pretrained/trot] [--out demo_output] [--seeds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import time

from agents.evaluation.plots import plot_transitions
from agents.evaluation.rollout import EpisodeSpec, load_policy
from agents.evaluation.runner import Runner
from agents.evaluation.terrain import TransitionsConfig, transitions
from agents.evaluation.video import RenderUnavailable, record_frames, write_video
from agents.policy import POLICY_FILES, SHIPPED_POLICY

VIDEO_FPS = 20.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policy", default=SHIPPED_POLICY)
    parser.add_argument("--out", default="demo_output")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--no-video", action="store_true")
    args = parser.parse_args()
    if not any(os.path.exists(os.path.join(args.policy, f)) for f in POLICY_FILES):
        from loco_suite.demo import main as stand_demo

        print(f"no trained policy in {args.policy} (see `make train`); running flat_stand")
        stand_demo()
        return
    os.makedirs(args.out, exist_ok=True)
    start = time.perf_counter()
    config = TransitionsConfig(terrains=("stairs",), seeds=args.seeds)
    with Runner(args.policy, workers=None) as runner:
        result = transitions(config, runner)
    metrics = result["metrics"]["stairs"]
    with open(os.path.join(args.out, "metrics.json"), "w") as f:
        json.dump(metrics, f, indent=2, default=float)
    written = plot_transitions(result, args.out)
    print(f"stairs_trot, scheduled 3.0 Hz / 0.8 m/s -> 2.0 Hz / 0.4 m/s, {args.seeds} seeds:")
    for key, value in metrics.items():
        print(f"  {key:>24}: {value}")
    if not args.no_video:
        try:
            frames = record_frames(EpisodeSpec(task="stairs_trot", schedule=True, seed=0),
                                   load_policy(args.policy))
            written.append(write_video(frames, os.path.join(args.out, "stairs_trot.mp4"),
                                       VIDEO_FPS / 2))
        except RenderUnavailable as error:
            print(f"no video: {error}")
    print(f"wrote {', '.join(written)} and metrics.json to {args.out}/ "
          f"in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
