"""The PPO update's time with rsl-rl's mirror loss against `agents.symmetry.MirrorSymmetry`.

    python -m benchmarks.mirror_loss [--checkpoint agents/pretrained/trot_rear/checkpoint.pt]

Collects one rollout with the checkpoint's run config (the training recipe: its task config,
48-step rollouts, Beta actions, mirror loss 5.0), then runs the same PPO update on it with
each extension in turn, from the same parameters, optimiser state and random stream, and
reports the median seconds per update and how far apart the two updated actors end up:
the same update up to float rounding, which Adam scales up to its step size where a
gradient is near zero. Writes benchmarks/results/mirror_loss.json.
"""

from __future__ import annotations

import agents  # noqa: F401  (first: its OpenMP wait policy must precede torch's import)

# isort: split
import argparse
import contextlib
import copy
import dataclasses
import io
import os
import statistics
import time

import torch
from rsl_rl.extensions import Symmetry

from agents.export import run_config_of
from agents.symmetry import MirrorSymmetry
from agents.train import CheckpointingRunner, layout_for, make_env
from benchmarks import write_results
from loco_suite.provenance import describe_machine

DEFAULT_CHECKPOINT = os.path.join("agents", "pretrained", "trot_rear", "checkpoint.pt")


def collected_runner(checkpoint: str) -> CheckpointingRunner:
    """A runner of the checkpoint's run config whose storage holds one fresh rollout."""
    _, config = layout_for(run_config_of(checkpoint))
    if config.mirror_loss_coef <= 0.0:
        raise ValueError(f"{checkpoint} was trained without the mirror loss")
    env = make_env(config)
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # rsl-rl prints the models, the log
            runner = CheckpointingRunner(env, config.rsl_rl_cfg(run_name="benchmark"), None,
                                         config)
            runner.load(checkpoint)
            runner.learn(1, init_at_random_ep_len=True)
    finally:
        env.close()
    return runner


def timed_update(runner: CheckpointingRunner, start: dict) -> tuple[float, torch.Tensor]:
    """Seconds of one PPO update from the state `start`, and the updated actor's parameters."""
    alg = runner.alg
    alg.actor.load_state_dict(start["actor"])
    alg.critic.load_state_dict(start["critic"])
    alg.optimizer.load_state_dict(start["optimizer"])
    alg.learning_rate = start["learning_rate"]
    torch.set_rng_state(start["rng"])
    alg.storage.step = alg.storage.num_transitions_per_env  # update() cleared it
    began = time.perf_counter()
    alg.update()
    seconds = time.perf_counter() - began
    return seconds, torch.cat([p.detach().ravel() for p in alg.actor.parameters()])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--checkpoint", default=DEFAULT_CHECKPOINT)
    parser.add_argument("--repeats", type=int, default=8, help="updates per extension")
    parser.add_argument("--out", default=os.path.join("benchmarks", "results",
                                                      "mirror_loss.json"))
    args = parser.parse_args()
    torch.set_num_threads(1)  # as the training recipe's learner on 2 cores
    runner = collected_runner(args.checkpoint)
    alg = runner.alg
    settings = {key: getattr(alg.symmetry, key) for key in
                ("env", "data_augmentation_func", "use_data_augmentation", "use_mirror_loss",
                 "mirror_loss_coeff")}
    with contextlib.redirect_stdout(io.StringIO()):
        extensions = {"rsl_rl": Symmetry(**settings), "ours": MirrorSymmetry(**settings)}
    start = {"actor": copy.deepcopy(alg.actor.state_dict()),
             "critic": copy.deepcopy(alg.critic.state_dict()),
             "optimizer": copy.deepcopy(alg.optimizer.state_dict()),
             "learning_rate": alg.learning_rate, "rng": torch.get_rng_state()}
    seconds: dict[str, list[float]] = {name: [] for name in extensions}
    updated: dict[str, torch.Tensor] = {}
    for _ in range(args.repeats):  # alternating, so the VM's drift slows both alike
        for name, extension in extensions.items():
            alg.symmetry = extension
            spent, updated[name] = timed_update(runner, start)
            seconds[name].append(spent)
    medians = {name: statistics.median(values) for name, values in seconds.items()}
    difference = float((updated["ours"] - updated["rsl_rl"]).abs().max())
    samples = alg.storage.num_envs * alg.storage.num_transitions_per_env
    machine = describe_machine()
    print(f"machine: {machine}; {args.checkpoint}'s run config, {samples} samples per update, "
          f"medians of {args.repeats}")
    for name, median in medians.items():
        print(f"{name:>8}: {median:.3f} s per update")
    print(f"ours / rsl-rl: {medians['ours'] / medians['rsl_rl']:.3f}; updated actors differ "
          f"by at most {difference:.2e} (Adam's step at the start: {start['learning_rate']:.1e})")
    write_results(args.out, machine, checkpoint=args.checkpoint, samples_per_update=samples,
                  seconds=seconds, median_seconds=medians, max_actor_difference=difference,
                  run_config=dataclasses.asdict(run_config_of(args.checkpoint)))


if __name__ == "__main__":
    main()
