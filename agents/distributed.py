"""Where one training process sits in a multi-GPU (torchrun) job, and what it may use.

rsl-rl's multi-GPU PPO is data-parallel (one rank per GPU, gradients all-reduced over NCCL), so
a rank needs its GPU (cuda:LOCAL_RANK), its share of the node's cores and its own seed.

    torchrun --nnodes 1 --nproc-per-node 4 -m agents.train --task curriculum_trot
    torchrun --nnodes 2 --nproc-per-node 8 --rdzv-backend c10d --rdzv-endpoint HOST:29400 \\
        -m agents.train --task curriculum_trot
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

SEED_STRIDE_PER_RANK = 1_000_003
"""Seed offset between ranks (a prime larger than any sub-env count): disjoint env seeds."""


@dataclass(frozen=True)
class RankLayout:
    """One process's place in the job; a single-process run is world_size 1, rank 0."""

    world_size: int
    rank: int
    local_rank: int
    local_world_size: int
    device: str
    num_workers: int
    seed: int

    @property
    def is_distributed(self) -> bool:
        return self.world_size > 1

    @property
    def is_main(self) -> bool:
        """Only the main rank writes checkpoints, exports and the summary (as rsl-rl logs)."""
        return self.rank == 0


def _int_variable(environ: Mapping[str, str], name: str, default: int) -> int:
    value = environ.get(name)
    if value is None:
        return default
    try:
        return int(value)
    except ValueError:
        raise ValueError(f"environment variable {name} must be an integer, got {value!r}") from None


def rank_layout(environ: Mapping[str, str], cpu_count: int, *, seed: int,
                device: str = "cpu", num_workers: int | None = None,
                cuda_device_count: int = 0) -> RankLayout:
    """The layout from torchrun's WORLD_SIZE, RANK, LOCAL_RANK and LOCAL_WORLD_SIZE; outside
    torchrun rank 0 on `device`, else cuda:LOCAL_RANK with the node's cores shared among its
    ranks and a per-rank seed. Pure, so tested on CPU; ValueError when the job cannot run."""
    world_size = _int_variable(environ, "WORLD_SIZE", 1)
    rank = _int_variable(environ, "RANK", 0)
    local_rank = _int_variable(environ, "LOCAL_RANK", 0)
    local_world_size = _int_variable(environ, "LOCAL_WORLD_SIZE", 1 if world_size == 1
                                     else world_size)
    if world_size < 1 or not 0 <= rank < world_size:
        raise ValueError(f"need 0 <= RANK < WORLD_SIZE, got RANK={rank}, WORLD_SIZE={world_size}")
    if not 0 <= local_rank < local_world_size <= world_size:
        raise ValueError(f"need 0 <= LOCAL_RANK < LOCAL_WORLD_SIZE <= WORLD_SIZE, got "
                         f"{local_rank}, {local_world_size}, {world_size}")
    if num_workers is not None and num_workers < 0:
        raise ValueError(f"num_workers must be >= 0 (0: in-process), got {num_workers}")
    if world_size == 1:
        workers = max(1, cpu_count) if num_workers is None else num_workers
        return RankLayout(1, 0, 0, 1, device, workers, seed)
    if cuda_device_count < local_world_size:
        raise ValueError(
            f"multi-GPU training (WORLD_SIZE={world_size}) needs one CUDA GPU per local rank: "
            f"rsl-rl's multi-GPU mode is CUDA + NCCL only, and this node has "
            f"{cuda_device_count} GPU(s) for {local_world_size} local rank(s). On CPUs, run one "
            f"process with --workers set to the cores.")
    if device not in ("cpu", f"cuda:{local_rank}", "cuda"):
        raise ValueError(f"under torchrun the device is cuda:LOCAL_RANK (cuda:{local_rank}); "
                         f"got --device {device!r}")
    workers = max(1, cpu_count // local_world_size) if num_workers is None else num_workers
    return RankLayout(world_size, rank, local_rank, local_world_size, f"cuda:{local_rank}",
                      workers, seed + SEED_STRIDE_PER_RANK * rank)
