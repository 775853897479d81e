"""The heightmap autoencoder (paper Sec. III-C, Fig. heightmap): 192 -> 128 -> 32 -> 128 -> 192.

MSE, Adam lr 1e-3, batch 32, 80/10/10 split (paper code). Readings enter as
clip(h / INPUT_SCALE_M, 0, 1) for the Sigmoid; `HeightmapEncoder` scales, so it takes raw metres.

    python -m agents.heightmap_autoencoder --data data/heightmaps.npz
"""

from __future__ import annotations

import argparse
import json
import os
import time
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from agents.checkpoints import atomic_torch_save
from agents.policy import PRETRAINED_DIR

INPUT_SCALE_M = 1.0
"""Readings are divided by this and clipped to [0, 1] (a reading past 1 m is a cliff)."""
NUM_RAYS = 192
LATENT_DIM = 32
HIDDEN_DIM = 128
ENCODER_PATH = os.path.join(PRETRAINED_DIR, "heightmap_encoder.pt")
MANIFEST_PATH = os.path.join(PRETRAINED_DIR, "heightmap_encoder.json")


class HeightmapEncoder(nn.Module):
    """Raw heightmap (..., 192) in m -> latent (..., 32)."""

    def __init__(self) -> None:
        super().__init__()
        self.input_scale_m = INPUT_SCALE_M  # an attribute, so TorchScript can see it
        self.net = nn.Sequential(nn.Linear(NUM_RAYS, HIDDEN_DIM), nn.ReLU(),
                                 nn.Linear(HIDDEN_DIM, LATENT_DIM))

    def forward(self, heights_m: torch.Tensor) -> torch.Tensor:
        return self.net(torch.clamp(heights_m / self.input_scale_m, 0.0, 1.0))


class HeightmapAutoencoder(nn.Module):
    """Encoder plus the mirror decoder; reconstructs the scaled heightmap in [0, 1]."""

    def __init__(self) -> None:
        super().__init__()
        self.encoder = HeightmapEncoder()
        self.decoder = nn.Sequential(nn.Linear(LATENT_DIM, HIDDEN_DIM), nn.ReLU(),
                                     nn.Linear(HIDDEN_DIM, NUM_RAYS), nn.Sigmoid())

    def forward(self, heights_m: torch.Tensor) -> torch.Tensor:
        return self.decoder(self.encoder(heights_m))


@dataclass(frozen=True)
class AutoencoderTrainingConfig:
    """Paper code's settings; epochs chosen so training takes about a minute on 2 cores."""

    learning_rate: float = 1e-3
    batch_size: int = 32
    epochs: int = 30
    split: tuple[float, float, float] = (0.8, 0.1, 0.1)
    seed: int = 0


def scaled(heights_m: torch.Tensor) -> torch.Tensor:
    return torch.clamp(heights_m / INPUT_SCALE_M, 0.0, 1.0)


def train(heightmaps: np.ndarray, terrains: np.ndarray,
          config: AutoencoderTrainingConfig = AutoencoderTrainingConfig(),
          progress: bool = True) -> tuple[HeightmapAutoencoder, dict]:
    """Trains on a random 80 % split; returns the model and test errors (mm) per terrain."""
    torch.manual_seed(config.seed)
    rng = np.random.default_rng(config.seed)
    order = rng.permutation(len(heightmaps))
    n_train = int(config.split[0] * len(order))
    n_val = int(config.split[1] * len(order))
    parts = np.split(order, [n_train, n_train + n_val])
    data = torch.as_tensor(heightmaps, dtype=torch.float32)
    train_x, val_x, test_x = (data[p] for p in parts)
    model = HeightmapAutoencoder()
    optimizer = torch.optim.Adam(model.parameters(), lr=config.learning_rate)
    loss_fn = nn.MSELoss()
    history = []
    if progress:
        from tqdm import trange
    epochs = trange(config.epochs, desc="autoencoder") if progress else range(config.epochs)
    start = time.perf_counter()
    for epoch in epochs:
        model.train()
        for batch in torch.randperm(len(train_x)).split(config.batch_size):
            x = train_x[batch]
            loss = loss_fn(model(x), scaled(x))
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        model.eval()
        with torch.no_grad():
            val = loss_fn(model(val_x), scaled(val_x)).item()
        history.append({"epoch": epoch, "val_mse": val})
    with torch.no_grad():
        error_m = (model(test_x) - scaled(test_x)) * INPUT_SCALE_M
    test_terrains = terrains[parts[2]]
    per_terrain = {
        str(t): float(1e3 * error_m[torch.as_tensor(test_terrains == t)].pow(2).mean().sqrt())
        for t in np.unique(test_terrains)
    }
    metrics = {
        "test_rmse_mm": float(1e3 * error_m.pow(2).mean().sqrt()),
        "test_rmse_mm_per_terrain": per_terrain,
        "final_val_mse": history[-1]["val_mse"],
        "train_seconds": time.perf_counter() - start,
        "samples": {"train": len(parts[0]), "val": len(parts[1]), "test": len(parts[2])},
    }
    return model, metrics


def save_encoder(model: HeightmapAutoencoder, manifest: dict, path: str = ENCODER_PATH,
                 manifest_path: str = MANIFEST_PATH) -> None:
    """Writes the encoder's weights (atomically) and its manifest."""
    os.makedirs(os.path.dirname(path), exist_ok=True)
    atomic_torch_save(model.encoder.state_dict(), path)
    with open(manifest_path, "w") as f:
        json.dump(manifest, f, indent=2, sort_keys=True)


def load_encoder(path: str = ENCODER_PATH) -> HeightmapEncoder:
    """The shipped (or given) frozen encoder, in eval mode with gradients off."""
    if not os.path.exists(path):
        raise FileNotFoundError(
            f"no heightmap encoder at {path}; train one with "
            "`python -m agents.heightmap_autoencoder` (see README)")
    encoder = HeightmapEncoder()
    try:
        encoder.load_state_dict(torch.load(path, map_location="cpu", weights_only=True))
    except (RuntimeError, KeyError) as error:
        raise ValueError(f"{path} is not a heightmap encoder checkpoint: {error}") from error
    encoder.eval()
    for parameter in encoder.parameters():
        parameter.requires_grad_(False)
    return encoder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--data", default=os.path.join("data", "heightmaps.npz"),
                        help="dataset from agents.heightmap_data (collected if missing)")
    parser.add_argument("--epochs", type=int, default=AutoencoderTrainingConfig.epochs)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=ENCODER_PATH)
    args = parser.parse_args()
    if not os.path.exists(args.data):
        from agents import heightmap_data
        dataset = heightmap_data.collect(seed=args.seed)
        os.makedirs(os.path.dirname(args.data) or ".", exist_ok=True)
        np.savez_compressed(args.data, **dataset)
    dataset = np.load(args.data)
    config = AutoencoderTrainingConfig(epochs=args.epochs, seed=args.seed)
    model, metrics = train(dataset["heightmaps"], dataset["terrain"], config)
    manifest = {
        "data": {"path": args.data, "samples": int(len(dataset["heightmaps"])),
                 "sweep": "agents.heightmap_data.SweepConfig() defaults"},
        "config": asdict(config),
        "input_scale_m": INPUT_SCALE_M,
        "metrics": metrics,
    }
    save_encoder(model, manifest, args.out, os.path.splitext(args.out)[0] + ".json")
    print(json.dumps(metrics, indent=2))


if __name__ == "__main__":
    main()
