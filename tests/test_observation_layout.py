"""The policy observation's table (loco_suite.tasks.observation_layout): sizes, slices, the
flat vector it lays out (bit-identical to the hand-written layout it replaced), the noise std,
the mirror maps (identical to agents.symmetry's former hand-built ones) and the input schema of
the shipped manifests."""

import json
from pathlib import Path

import numpy as np
import pytest

import loco_suite
from loco_suite.tasks import observation_layout as layout
from loco_suite.tasks import observations as keys
from loco_suite.tasks.observations import (
    NoiseConfig,
    paper_observation,
    policy_observation,
)
from loco_suite.walkers.ray_grid import BODY_RAY_GRID, REAR_RAY_GRID, RayGridConfig

REPO = Path(__file__).resolve().parents[1]
MIRROR_LEG = (1, 0, 3, 2)


def test_sizes_and_slices():
    assert [layout.policy_size(r) for r in (False, True, "hips", "body")] == [268, 332, 332, 380]
    assert layout.policy_size(None) == 268 and layout.policy_size(BODY_RAY_GRID) == 380
    assert layout.flat_size(layout.PAPER_OBSERVATION) == 268
    assert layout.proprioceptive_size() == 76
    assert layout.field_slices(layout.policy_fields("body")) == {
        keys.BASE_LINEAR_VELOCITY: slice(0, 3), keys.IMU: slice(3, 18),
        keys.JOINT_ANGLES: slice(18, 54), keys.REFERENCE_CONTACTS: slice(54, 74),
        keys.TARGET_DISPLACEMENT: slice(74, 76), keys.HEIGHTMAP: slice(76, 268),
        keys.REAR_HEIGHTMAP: slice(268, 380)}
    assert layout.flat_size(layout.PRIVILEGED_OBSERVATION) == 13
    with pytest.raises(ValueError, match="rear_heightmap"):
        layout.policy_fields("sideways")


def _old_paper_vector(observation):
    """The hand-written layout `paper_observation` had before the table (one env)."""
    parts = [observation[keys.BASE_LINEAR_VELOCITY], np.asarray(observation[keys.IMU])[::-1],
             np.asarray(observation[keys.JOINT_ANGLES])[::-1], observation[keys.REFERENCE_CONTACTS],
             observation[keys.TARGET_DISPLACEMENT], observation[keys.HEIGHTMAP]]
    return np.concatenate([np.asarray(p, np.float64).ravel() for p in parts])


@pytest.mark.parametrize("rear", [False, "body"])
def test_the_vector_is_the_hand_written_layout_bit_for_bit(rear):
    env = loco_suite.load("a1", "stairs_trot", seed=0, rear_heightmap=rear)
    timestep = env.reset()
    rng = np.random.default_rng(0)
    observations = []
    for _ in range(4):
        timestep = env.step(rng.uniform(-0.2, 0.2, 12))
        observations.append(timestep.observation)
    env.close()
    for observation in observations:
        old = _old_paper_vector(observation)
        if rear:
            old = np.concatenate([old, np.asarray(observation[keys.REAR_HEIGHTMAP], np.float64)])
        new = policy_observation(observation)
        assert new.dtype == np.float64 and np.array_equal(new, old)
        assert np.array_equal(paper_observation(observation), old[:268])
        encoded = paper_observation(observation, lambda h: h[:32] * 2.0)
        assert np.array_equal(encoded, np.concatenate([old[:76], old[76:108] * 2.0]))
    stacked = {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    vectors = np.stack([policy_observation(o) for o in observations])
    assert np.array_equal(layout.flatten(stacked, layout.POLICY_OBSERVATION), vectors)
    assert np.array_equal(layout.flatten(stacked, layout.PAPER_OBSERVATION), vectors[:, :268])
    assert vectors.shape[1] == layout.policy_size(rear)


def test_noise_std_per_key_is_the_noise_configs():
    for scale in (0.0, 1.0, 5.0, 25.0, 0.3):
        noise = NoiseConfig(noise_scale=scale)
        imu = scale * np.array([noise.roll_pitch_rad] * 2 + [noise.angular_velocity_radps] * 3)
        assert np.array_equal(layout.noise_std(keys.IMU, noise), imu)
        for key, std in ((keys.JOINT_ANGLES, noise.joint_angle_rad),
                         (keys.HEIGHTMAP, noise.heightmap_m),
                         (keys.REAR_HEIGHTMAP, noise.heightmap_m)):
            assert np.array_equal(layout.noise_std(key, noise), np.full(1, scale * std))
        for key in (keys.BASE_LINEAR_VELOCITY, keys.REFERENCE_CONTACTS, keys.TARGET_DISPLACEMENT):
            assert not np.any(layout.noise_std(key, noise))
    # The batch draws noise for the table's noisy fields (in composer's draw order).
    from loco_suite.tasks.observation_buffers import NOISY_KEYS
    assert set(NOISY_KEYS) == {f.key for f in layout.POLICY_OBSERVATION if f.noise}


def _old_policy_maps(rear_grid):
    """agents.symmetry's hand-built maps before the table, for the 268 (+ rear grid) vector."""
    def cells(grid):
        return np.arange(grid.num_rays).reshape(grid.num_y, grid.num_x)[::-1].ravel()
    joint_index = np.array([MIRROR_LEG[leg] * 3 + joint for leg in range(4) for joint in range(3)])
    joint_signs = np.tile([-1.0, 1.0, 1.0], 4)
    index, signs, start = [np.arange(3)], [np.array([1.0, -1.0, 1.0])], 3
    for _ in range(3):
        index.append(start + np.arange(5))
        signs.append(np.array((-1.0, 1.0, -1.0, 1.0, -1.0)))
        start += 5
    for _ in range(3):
        index.append(start + joint_index)
        signs.append(joint_signs)
        start += 12
    index.append(start + (np.arange(5)[:, None] * 4 + np.array(MIRROR_LEG)).ravel())
    signs.append(np.ones(20))
    start += 20
    index.append(start + np.arange(2))
    signs.append(np.array([1.0, -1.0]))
    start += 2
    index.append(start + cells(RayGridConfig()))
    signs.append(np.ones(192))
    start += 192
    if rear_grid is not None:
        index.append(start + cells(rear_grid))
        signs.append(np.ones(rear_grid.num_rays))
    return np.concatenate(index), np.concatenate(signs), joint_index, joint_signs


@pytest.mark.parametrize("rear,grid", [(False, None), (True, REAR_RAY_GRID),
                                       ("body", BODY_RAY_GRID)])
def test_mirror_maps_are_the_former_hand_built_ones(rear, grid):
    old_index, old_signs, joint_index, joint_signs = _old_policy_maps(grid)
    index, signs = layout.mirror_maps(layout.policy_fields(rear))
    assert index.dtype == old_index.dtype and signs.dtype == old_signs.dtype
    assert np.array_equal(index, old_index) and np.array_equal(signs, old_signs)
    # a mirror twice is the identity
    assert np.array_equal(index[index], np.arange(index.size))
    assert np.array_equal(signs * signs[index], np.ones(index.size))
    step_index, step_signs = layout.step_mirror_maps(layout.field(keys.JOINT_ANGLES))
    assert np.array_equal(step_index, joint_index) and np.array_equal(step_signs, joint_signs)
    privileged_index, privileged_signs = layout.mirror_maps(layout.PRIVILEGED_OBSERVATION)
    legs = np.array(MIRROR_LEG)
    assert np.array_equal(privileged_index, np.concatenate([legs, 4 + legs, 8 + np.arange(5)]))
    assert np.array_equal(privileged_signs, np.where(np.arange(13) == 10, -1.0, 1.0))


def test_agents_read_the_table():
    pytest.importorskip("torch")
    from agents import models, observation_groups, policy, symmetry

    assert observation_groups.POLICY_HEIGHTMAP_START == models.HEIGHTMAP_START == 76
    assert models.HEIGHTMAP_SIZE == 192
    assert policy.REAR_HEIGHTMAP_BY_INPUT_SIZE == {268: False, 332: True, 380: "body"}
    assert sorted(symmetry._MAPS["policy"]) == [268, 332, 380]
    for size, (index, signs) in symmetry._MAPS["policy"].items():
        rear = policy.REAR_HEIGHTMAP_BY_INPUT_SIZE[size]
        expected = layout.mirror_maps(layout.policy_fields(rear))
        assert np.array_equal(index, expected[0]) and np.array_equal(signs, expected[1])


def test_input_schema():
    schema = layout.input_schema("body")
    assert json.loads(json.dumps(schema)) == schema
    assert [entry["key"] for entry in schema] == [f.key for f in layout.policy_fields("body")]
    offset = 0
    for entry in schema:
        assert entry["offset"] == offset and entry["size"] == int(np.prod(entry["shape"]))
        offset += entry["size"]
    assert offset == 380
    assert {e["key"]: e["shape"] for e in schema}[keys.IMU] == [3, 5]
    assert {e["key"]: e["shape"] for e in schema}[keys.REAR_HEIGHTMAP] == [8, 14]
    assert layout.input_schema(False) == schema[:-1]


@pytest.mark.parametrize("name", ["trot", "trot_rear"])
def test_shipped_manifests_carry_the_tables_schema(name):
    with open(REPO / "agents" / "pretrained" / name / "manifest.json") as f:
        manifest = json.load(f)
    rear = manifest["config"]["task_kwargs"].get("rear_heightmap", False)
    assert manifest["input_schema"] == layout.input_schema(rear)
    assert sum(e["size"] for e in manifest["input_schema"]) == {"trot": 268, "trot_rear": 380}[name]
