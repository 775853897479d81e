"""Heightmap dataset for the autoencoder (paper Sec. III-C): a "hovering" A1 swept along
every terrain type and difficulty, one 12 x 16 scan every 0.05 m; the base is placed (with
small random offsets, as a walking robot's) above the terrain and the rays cast, no physics.

    python -m agents.heightmap_data --out data/heightmaps.npz
"""

from __future__ import annotations

import argparse
import os
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

import loco_suite
from loco_suite.walkers.batch_scan import BatchRayCaster


@dataclass(frozen=True)
class SweepConfig:
    """Which terrains, heights and poses are swept (heights in m, paper's test ranges)."""

    terrain_heights_m: tuple[tuple[str, tuple[float, ...]], ...] = (
        ("platforms", (0.02, 0.05, 0.07, 0.09, 0.11)),
        ("hurdles", (0.03, 0.045, 0.06, 0.08)),
        ("heightfield", (0.02, 0.05, 0.08)),
        ("stairs", (0.03, 0.05, 0.07, 0.09)),
    )
    flat_samples: int = 400
    episodes_per_height: int = 4
    step_m: float = 0.05
    start_x_m: float = -0.5
    past_end_m: float = 1.0
    base_height_m: float = 0.27
    height_jitter_m: float = 0.03
    lateral_range_m: float = 0.5
    yaw_range_rad: float = 0.15


def _sweep(env, config: SweepConfig, rng: np.random.Generator) -> np.ndarray:
    """Scans along one episode's course; returns (n, 192) heights."""
    task = env.task
    arena, walker = task.arena, task.walker
    physics = env.physics
    xs = np.arange(config.start_x_m, arena.course_end_x_m + config.past_end_m, config.step_m)
    ys = rng.uniform(-config.lateral_range_m, config.lateral_range_m, xs.size)
    ground = arena.terrain_height(xs, ys)
    zs = ground + config.base_height_m + rng.uniform(-1, 1, xs.size) * config.height_jitter_m
    yaws = rng.uniform(-config.yaw_range_rad, config.yaw_range_rad, xs.size)
    scanner = walker.scanner
    caster = BatchRayCaster([scanner], [physics.model.ptr], [physics.data.ptr])  # as the task
    geom_id = np.empty((1, scanner.config.num_rays), np.int32)
    dist = np.empty(geom_id.shape)
    heights = []
    for x, y, z, yaw in zip(xs, ys, zs, yaws, strict=True):
        caster.cast(np.array([[x, y, z]]), np.array([yaw]), np.ones(1, bool), geom_id, dist)
        heights.append(scanner.heights(dist, geom_id)[0])
    return np.array(heights)


def collect(config: SweepConfig = SweepConfig(), seed: int = 0) -> dict[str, np.ndarray]:
    """Returns {"heightmaps" (N, 192) float32, "terrain" (N,) str, "height_m" (N,)}."""
    rng = np.random.default_rng(seed)
    jobs = [(name, h, e) for name, heights in config.terrain_heights_m for h in heights
            for e in range(config.episodes_per_height)]
    maps, terrains, heights = [], [], []
    flat = loco_suite.load("a1", "flat_trot", seed=seed, noise_scale=0.0)
    flat.reset()
    flat_maps = []
    while len(flat_maps) < config.flat_samples:
        flat_maps.extend(_sweep(flat, config, rng))
    maps.append(np.array(flat_maps[: config.flat_samples]))
    terrains += ["flat"] * config.flat_samples
    heights += [0.0] * config.flat_samples
    for name, height, episode in tqdm(jobs, desc="hovering sweeps"):
        env = loco_suite.load("a1", f"{name}_trot", seed=seed * 1000 + episode, height=height,
                              noise_scale=0.0)
        env.reset()
        scans = _sweep(env, config, rng)
        maps.append(scans)
        terrains += [name] * len(scans)
        heights += [height] * len(scans)
    return {
        "heightmaps": np.concatenate(maps).astype(np.float32),
        "terrain": np.array(terrains),
        "height_m": np.array(heights, dtype=np.float32),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=os.path.join("data", "heightmaps.npz"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    dataset = collect(seed=args.seed)
    os.makedirs(os.path.dirname(args.out) or ".", exist_ok=True)
    np.savez_compressed(args.out, **dataset)
    counts = {t: int((dataset["terrain"] == t).sum()) for t in np.unique(dataset["terrain"])}
    print(f"saved {len(dataset['heightmaps'])} heightmaps to {args.out}: {counts}")


if __name__ == "__main__":
    main()
