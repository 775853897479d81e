"""The paper's evaluation suite (Sec. IV): seven experiments, their metrics, figures, report.

    from agents.evaluation import EXPERIMENTS, Runner
    with Runner("agents/pretrained/trot", workers=2) as runner:
        result = EXPERIMENTS["noise"].run(EXPERIMENTS["noise"].config_cls(seeds=5), runner)

Each experiment is ``run(config, runner) -> dict`` (:mod:`agents.evaluation.common`) with a
frozen config of the paper's protocol, and ``plot(result, out_dir)``; CLI: `agents.evaluate`.
"""

from agents.evaluation.episode_batch import run_episode
from agents.evaluation.rollout import EpisodeSpec, Trace, ZeroPolicy
from agents.evaluation.runner import Runner
from agents.evaluation.suite import EXPERIMENTS, default_configs, run_experiments

__all__ = [
    "EXPERIMENTS", "EpisodeSpec", "Runner", "Trace", "ZeroPolicy", "default_configs",
    "run_episode", "run_experiments",
]
