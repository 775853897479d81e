"""`RslRlVecEnv`: a `BatchedEnv` behind rsl-rl 5.5's `VecEnv` interface (torch tensors).

    batched = BatchedEnv(TaskFactory("a1", "flat_stand"), num_envs=64, seed=0)
    env = RslRlVecEnv(batched)
    runner = OnPolicyRunner(env, copy.deepcopy(train_cfg), log_dir, device="cpu")
    runner.learn(100, init_at_random_ep_len=True)

`episode_length_buf` is honoured: a sub-env whose count reaches `max_episode_length` times out,
so `init_at_random_ep_len=True` staggers the first episodes (as in Isaac Lab).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from loco_suite.tasks.curriculum import Curriculum
from loco_suite.wrappers.batched import BatchedEnv


class RslRlVecEnv(VecEnv):
    """rsl-rl view of a `BatchedEnv` whose task has a fixed episode length; actions are clipped
    (NaN: 0) and non-finite observations and rewards zeroed, so a diverged sub-env cannot poison
    the batch. Tensors are reassigned, never written in place (`learn()` is in inference mode)."""

    def __init__(self, env: BatchedEnv, *, device: str | torch.device = "cpu",
                 cfg: dict[str, Any] | None = None) -> None:
        if env.max_episode_steps is None:
            raise ValueError("the task has no fixed episode length (env.task.timing)")
        self.env = env
        self.num_envs = env.num_envs
        self.num_actions = env.num_actions
        self.max_episode_length = env.max_episode_steps
        self.device = torch.device(device)
        self.cfg = cfg if cfg is not None else {
            "num_envs": env.num_envs, "num_workers": env.num_workers,
            "max_episode_length": env.max_episode_steps,
        }
        self.episode_length_buf = torch.zeros(self.num_envs, dtype=torch.long, device=self.device)
        self._action_low = torch.as_tensor(env.action_low, dtype=torch.float32, device=self.device)
        self._action_high = torch.as_tensor(env.action_high, dtype=torch.float32,
                                            device=self.device)
        self._observations = self._to_tensordict(env.observations)
        configs = [c for c in env.call_task("curriculum_config") if c is not None]
        self._curriculum = Curriculum(configs[0]) if configs else None
        """One curriculum shared by every sub-env: the training process owns the state."""

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(array).to(self.device)

    def _to_tensordict(self, observations: dict[str, np.ndarray]) -> TensorDict:
        groups = {group: torch.nan_to_num(self._tensor(array), nan=0.0, posinf=0.0, neginf=0.0)
                  for group, array in observations.items()}
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)

    def get_observations(self) -> TensorDict:
        """Current observation groups, each (num_envs, size) float32."""
        return self._observations.clone()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """Steps every sub-env (finished ones reset); extras: "time_outs", truncations to
        bootstrap, and "log", per `info_fn` key the mean over the episodes ended in this step."""
        actions = torch.clamp(torch.nan_to_num(actions.detach().to(self.device, torch.float32),
                                               nan=0.0), self._action_low, self._action_high)
        lengths = self.episode_length_buf + 1
        truncate = (lengths >= self.max_episode_length).cpu().numpy()
        observations, rewards, dones, infos = self.env.step(actions.cpu().numpy(), truncate)
        done = self._tensor(dones)
        self.episode_length_buf = torch.where(done, torch.zeros_like(lengths), lengths)
        self._observations = self._to_tensordict(observations)
        rewards_t = torch.nan_to_num(self._tensor(rewards), nan=0.0, posinf=0.0, neginf=0.0)
        log = dict(infos["log"])
        if self._curriculum is not None:
            self._update_curriculum(done_any=bool(dones.any()))
            log.update(self._curriculum.log_dict())
        extras = {"time_outs": self._tensor(infos["time_outs"]), "log": log}
        return self._observations.clone(), rewards_t, done.long(), extras

    def _update_curriculum(self, done_any: bool) -> None:
        """Feeds finished episodes to the shared curriculum; pushes new levels to all."""
        if not done_any:
            return
        levels = self._curriculum.levels
        for reports in self.env.call_task("pop_episode_reports"):
            for report in reports or ():
                self._curriculum.report_episode(*report)
        if self._curriculum.levels != levels:
            self.env.call_task("set_curriculum_state", self._curriculum.state_dict())

    def curriculum_state(self) -> dict | None:
        """The shared curriculum's state (for checkpoints), or None without a curriculum."""
        return None if self._curriculum is None else self._curriculum.state_dict()

    def set_curriculum_state(self, state: dict) -> None:
        """Restores the shared curriculum (from a checkpoint) in this process and every sub-env."""
        if self._curriculum is None:
            raise ValueError("this task has no curriculum to restore")
        self._curriculum.load_state_dict(state)
        self.env.call_task("set_curriculum_state", self._curriculum.state_dict())

    def close(self) -> None:
        """Closes the underlying `BatchedEnv`."""
        self.env.close()
