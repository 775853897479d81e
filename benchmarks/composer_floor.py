"""The floor of a composer environment here: control steps/s of a task that does nothing.

    python -m benchmarks.composer_floor [--steps 2000]

`benchmarks.throughput` compares each loco_suite task, one env alone, with raw
`mj_step(model, data, 25)` of the same model. This asks how much of the gap any composer
task would leave: `PhysicsOnly` writes the random action to the PD targets, steps the same
physics in one call into C (`LocoEnvironment`, as every loco_suite task does), enables no
observable and returns a zero reward. Its env/raw ratio is the most a composer task can
reach on this machine. A second row per terrain enables one observable, the walker's
192-ray heightmap, the one input the paper's policy cannot do without. The ratios are
measured by `benchmarks.throughput.measure_env`, the raw replay interleaved with the env.
Prints a table and writes JSON to benchmarks/results/composer_floor.json.
"""

from __future__ import annotations

import argparse
import os

import numpy as np

from benchmarks import write_results
from benchmarks.throughput import measure_env
from loco_suite.a1_tasks import TERRAINS, default_locomotion_config
from loco_suite.arenas import Flat
from loco_suite.provenance import describe_machine
from loco_suite.simulation.environment import LocoEnvironment
from loco_suite.tasks.base import LocoTask
from loco_suite.walkers.a1 import A1, STAND_POSE_RAD

FLOOR_TERRAINS = ("flat", *TERRAINS)


class PhysicsOnly(LocoTask):
    """Random joint targets around the stand, the physics, nothing else (optionally the
    heightmap observable)."""

    def __init__(self, walker: A1, arena, action_bound_rad: float, heightmap: bool) -> None:
        super().__init__(walker, arena)
        self._bound_rad = action_bound_rad
        walker.observables.heightmap.enabled = heightmap

    def action_spec(self, physics):
        return self.joint_target_spec(self._bound_rad)

    def before_step(self, physics, action, random_state) -> None:
        self.walker.set_joint_targets(physics, STAND_POSE_RAD + np.asarray(action))

    def get_reward(self, physics) -> float:
        return 0.0


def floor_env(terrain: str, heightmap: bool, seed: int = 0) -> LocoEnvironment:
    """A `PhysicsOnly` env on `terrain` ("flat" or a `TERRAINS` name, default config), with
    the locomotion tasks' action bound and time limit."""
    if terrain not in FLOOR_TERRAINS:
        raise ValueError(f"unknown terrain {terrain!r}; valid: {FLOOR_TERRAINS}")
    arena = Flat() if terrain == "flat" else TERRAINS[terrain]()
    config = default_locomotion_config("trot")
    task = PhysicsOnly(A1(), arena, config.actions.clip_rad, heightmap)
    return LocoEnvironment(task, time_limit=config.timing.time_limit_s, random_state=seed)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--terrains", nargs="+", default=list(FLOOR_TERRAINS),
                        choices=FLOOR_TERRAINS)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--out", default=os.path.join("benchmarks", "results",
                                                      "composer_floor.json"))
    args = parser.parse_args()
    machine = describe_machine()
    print(f"machine: {machine}; one process, one env, random actions, {args.steps} control "
          f"steps")
    print(f"{'terrain':<13}{'observables':<13}{'env steps/s':>12}{'raw steps/s':>12}"
          f"{'ratio':>8}{'same':>6}")
    results: dict[str, dict] = {}
    for terrain in args.terrains:
        for heightmap in (False, True):
            row = measure_env(floor_env(terrain, heightmap), args.steps)
            observed = "heightmap" if heightmap else "none"
            results.setdefault(terrain, {})[observed] = row
            print(f"{terrain:<13}{observed:<13}{row['env_steps_per_s']:>12.0f}"
                  f"{row['raw_steps_per_s']:>12.0f}{row['ratio']:>8.2f}"
                  f"{'yes' if row['same_trajectory'] else 'NO':>6}")
    write_results(args.out, machine, steps=args.steps, actions="random actions",
                  results=results)


if __name__ == "__main__":
    main()
