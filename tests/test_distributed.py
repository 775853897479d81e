"""The multi-GPU launcher logic (torchrun's variables to a rank layout), run on CPU."""

import os
import subprocess
import sys

import pytest

from agents.distributed import SEED_STRIDE_PER_RANK, rank_layout

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def torchrun_environ(rank: int, world: int, local_world: int) -> dict[str, str]:
    return {"WORLD_SIZE": str(world), "RANK": str(rank), "LOCAL_RANK": str(rank % local_world),
            "LOCAL_WORLD_SIZE": str(local_world)}


def test_single_process_uses_every_core_on_the_given_device():
    layout = rank_layout({}, 16, seed=7)
    assert (layout.world_size, layout.rank, layout.device, layout.num_workers, layout.seed) == \
        (1, 0, "cpu", 16, 7)
    assert layout.is_main and not layout.is_distributed
    assert rank_layout({}, 2, seed=0, num_workers=0).num_workers == 0


def test_two_nodes_of_four_gpus_split_cores_and_seeds():
    layouts = [rank_layout(torchrun_environ(r, 8, 4), 32, seed=3, cuda_device_count=4)
               for r in range(8)]
    assert [lay.device for lay in layouts] == [f"cuda:{r % 4}" for r in range(8)]
    assert all(lay.num_workers == 8 for lay in layouts)  # 32 cores / 4 ranks per node
    assert [lay.seed for lay in layouts] == [3 + SEED_STRIDE_PER_RANK * r for r in range(8)]
    assert [lay.is_main for lay in layouts] == [True] + [False] * 7


def test_explicit_workers_are_kept_per_rank():
    layout = rank_layout(torchrun_environ(1, 2, 2), 16, seed=0, num_workers=3,
                         cuda_device_count=2)
    assert layout.num_workers == 3 and layout.device == "cuda:1"


@pytest.mark.parametrize("environ, gpus, match", [
    (torchrun_environ(0, 2, 2), 0, "CUDA"),
    (torchrun_environ(0, 2, 2), 1, "one CUDA GPU per local rank"),
    ({"WORLD_SIZE": "2", "RANK": "2"}, 2, "RANK < WORLD_SIZE"),
    ({"WORLD_SIZE": "two"}, 2, "WORLD_SIZE must be an integer"),
])
def test_impossible_jobs_are_refused_with_the_reason(environ, gpus, match):
    with pytest.raises(ValueError, match=match):
        rank_layout(environ, 2, seed=0, cuda_device_count=gpus)


def test_cpu_device_under_torchrun_becomes_the_local_gpu():
    assert rank_layout(torchrun_environ(1, 2, 2), 2, seed=0,
                       cuda_device_count=2).device == "cuda:1"
    with pytest.raises(ValueError, match="cuda:LOCAL_RANK"):
        rank_layout(torchrun_environ(1, 2, 2), 2, seed=0, device="cuda:0", cuda_device_count=2)


def test_training_cli_under_torchrun_variables_without_gpus_fails_before_simulating(tmp_path):
    pytest.importorskip("torch")
    env = {**os.environ, **torchrun_environ(0, 2, 2), "MASTER_ADDR": "127.0.0.1",
           "MASTER_PORT": "29511"}
    result = subprocess.run(
        [sys.executable, "-m", "agents.train", "--task", "flat_trot", "--iterations", "1",
         "--log-dir", str(tmp_path / "run")], cwd=REPO, env=env, capture_output=True,
        text=True, timeout=120)
    assert result.returncode != 0
    assert "CUDA + NCCL only" in result.stderr
    assert not (tmp_path / "run").exists()
