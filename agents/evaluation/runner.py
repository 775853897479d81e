"""Runs many EpisodeSpecs over a process pool with a progress bar (or in this process).

Policies are named (a path for `agents.policy.load`, or "zero") and loaded once per worker; a
callable works in-process, and with a pool if picklable.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.pool
import os
from collections.abc import Sequence

from tqdm import tqdm

from agents.evaluation.episode_batch import batch_groups, run_episodes
from agents.evaluation.rollout import EpisodeSpec, PolicyFn, PolicyLike, Trace, load_policy

_WORKER_POLICIES: dict[str, PolicyFn] = {}
_WORKER_DEFAULT: list[PolicyLike] = []


def limit_threads() -> None:
    """One intra-op thread per worker: the pool already fills the cores (10x faster torch)."""
    try:
        import torch
    except ImportError:
        return
    torch.set_num_threads(1)


def _worker_init(default_policy: PolicyLike) -> None:
    limit_threads()
    _WORKER_DEFAULT[:] = [default_policy]


def _policy_for(spec: EpisodeSpec, default: PolicyLike) -> PolicyFn:
    name = spec.policy if spec.policy is not None else default
    if callable(name):
        return name
    if name not in _WORKER_POLICIES:
        _WORKER_POLICIES[name] = load_policy(name)
    return _WORKER_POLICIES[name]


Chunk = tuple[list[int], list[EpisodeSpec]]
"""Indices of specs in a Runner's list, and the specs."""


def run_chunk(item: Chunk, default_policy: PolicyLike) -> tuple[list[int], list[Trace]]:
    """Runs one chunk of specs that differ only in their seed, as one batch."""
    indices, specs = item
    return indices, run_episodes(specs, _policy_for(specs[0], default_policy))


def _worker_run(item: Chunk) -> tuple[list[int], list[Trace]]:
    return run_chunk(item, _WORKER_DEFAULT[0])


class Runner:
    """Runs EpisodeSpecs with a default policy, in-process (``workers`` <= 1) or over a pool
    kept until :meth:`close`; ``batched`` steps episodes that differ only in their seed as one
    LocomotionBatch (the same episodes to the last digit, ~1.2x faster)."""

    def __init__(self, policy: PolicyLike = "zero", workers: int | None = 1,
                 progress: bool = True, batched: bool = True) -> None:
        self.policy = policy
        self.workers = (os.cpu_count() or 1) if workers is None else workers
        self.progress = progress
        self.batched = batched
        self._pool: multiprocessing.pool.Pool | None = None

    def __enter__(self) -> Runner:
        return self

    def __exit__(self, exc_type: type | None, *exc_info: object) -> None:
        self.close(terminate=exc_type is not None)

    def close(self, terminate: bool = False) -> None:
        """Stop the pool: let it finish, or with ``terminate`` drop its pending episodes."""
        if self._pool is not None:
            if terminate:
                self._pool.terminate()
            else:
                self._pool.close()
            self._pool.join()
            self._pool = None

    def _get_pool(self) -> multiprocessing.pool.Pool:
        if self._pool is None:
            methods = multiprocessing.get_all_start_methods()
            context = multiprocessing.get_context(
                "forkserver" if "forkserver" in methods else "spawn")
            self._pool = context.Pool(self.workers, initializer=_worker_init,
                                      initargs=(self.policy,))
        return self._pool

    def run(self, specs: Sequence[EpisodeSpec], desc: str = "episodes") -> list[Trace]:
        """Traces of ``specs``, in their order."""
        bar = tqdm(total=len(specs), desc=desc, disable=not self.progress, leave=False)
        results: list[Trace | None] = [None] * len(specs)
        chunks = (batch_groups(specs, self.workers) if self.batched
                  else [[i] for i in range(len(specs))])
        items = [(chunk, [specs[i] for i in chunk]) for chunk in chunks]
        try:
            if self.workers <= 1 or len(items) <= 1:
                replies = (run_chunk(item, self.policy) for item in items)
            else:
                replies = self._get_pool().imap_unordered(_worker_run, items)
            for chunk, traces in replies:
                for i, trace in zip(chunk, traces, strict=True):
                    results[i] = trace
                bar.update(len(chunk))
        finally:
            bar.close()
        return [r for r in results if r is not None]
