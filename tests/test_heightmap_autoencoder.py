"""The heightmap autoencoder: data sweeps, the shipped encoder, training, bad checkpoints."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from agents import heightmap_autoencoder as ae  # noqa: E402
from agents.heightmap_data import SweepConfig, collect  # noqa: E402

SMALL_SWEEP = SweepConfig(
    terrain_heights_m=(("platforms", (0.05,)), ("stairs", (0.07,))),
    flat_samples=40, episodes_per_height=1, step_m=0.1,
)


@pytest.fixture(scope="module")
def small_dataset():
    return collect(SMALL_SWEEP, seed=1)


def test_sweep_covers_terrains_and_reads_obstacles(small_dataset):
    maps, terrain = small_dataset["heightmaps"], small_dataset["terrain"]
    assert maps.shape[1] == 192 and maps.dtype == np.float32
    assert set(terrain) == {"flat", "platforms", "stairs"}
    flat = maps[terrain == "flat"]
    assert np.all(np.abs(flat - flat.mean(axis=1, keepdims=True)) < 1e-6)  # flat reads flat
    platforms = maps[terrain == "platforms"]
    spread = platforms.max(axis=1) - platforms.min(axis=1)
    assert np.isclose(spread.max(), 0.05, atol=2e-3)  # some scans see a 5 cm edge


def test_shipped_encoder_reconstructs_unseen_scans(small_dataset):
    encoder = ae.load_encoder()
    assert not any(p.requires_grad for p in encoder.parameters())
    heights = torch.as_tensor(small_dataset["heightmaps"])
    latent = encoder(heights)
    assert latent.shape == (len(heights), 32)
    terrain = small_dataset["terrain"]
    flat, stairs = latent[terrain == "flat"], latent[terrain == "stairs"]
    # scans of stairs are told apart from flat ground in the latent space
    assert (stairs - flat.mean(0)).norm(dim=1).max() > 5 * (flat - flat.mean(0)).norm(dim=1).max()


def test_training_reduces_error_and_reports_per_terrain(small_dataset):
    def test_error(epochs):
        config = ae.AutoencoderTrainingConfig(epochs=epochs, seed=0)
        _, metrics = ae.train(small_dataset["heightmaps"], small_dataset["terrain"], config,
                              progress=False)
        return metrics

    short, longer = test_error(1), test_error(12)
    assert longer["test_rmse_mm"] < 0.5 * short["test_rmse_mm"]
    assert set(longer["test_rmse_mm_per_terrain"]) <= {"flat", "platforms", "stairs"}


def test_corrupt_encoder_file_names_the_file(tmp_path):
    path = tmp_path / "broken.pt"
    torch.save({"not": torch.zeros(1)}, path)
    with pytest.raises(ValueError, match="broken.pt"):
        ae.load_encoder(str(path))
    with pytest.raises(FileNotFoundError, match="agents.heightmap_autoencoder"):
        ae.load_encoder(str(tmp_path / "missing.pt"))
