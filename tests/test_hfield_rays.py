"""The compiled height-field ray cast against `mujoco.mj_rayHfield`: the same numbers."""

import mujoco
import numpy as np
import pytest

_hfield_rays = pytest.importorskip("loco_suite.walkers._hfield_rays")

FIELD_XML = """
<mujoco>
  <asset><hfield name="field" nrow="{nrow}" ncol="{ncol}" size="{size}"/></asset>
  <worldbody>
    <geom name="field" type="hfield" hfield="field" pos="{pos}" euler="{euler}"/>
  </worldbody>
</mujoco>
"""


def field_model(nrow: int, ncol: int, size: str, pos: str, euler: str, seed: int):
    """A model holding one height field with random samples in [0, 1] (some exactly 0)."""
    model = mujoco.MjModel.from_xml_string(FIELD_XML.format(nrow=nrow, ncol=ncol, size=size,
                                                            pos=pos, euler=euler))
    rng = np.random.default_rng(seed)
    samples = rng.uniform(0.0, 1.0, nrow * ncol)
    samples[rng.uniform(size=samples.size) < 0.2] = 0.0
    model.hfield_data[:] = samples
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def cast(model, data, origin: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    nrow, ncol = int(model.hfield_nrow[0]), int(model.hfield_ncol[0])
    out = np.empty(len(dirs))
    _hfield_rays.distances(model.hfield_data, nrow, ncol, model.hfield_size[0].copy(),
                           data.geom_xpos[0].copy(), data.geom_xmat[0].copy(), origin,
                           np.ascontiguousarray(dirs), out)
    return out


@pytest.mark.parametrize("nrow, ncol, size, pos, euler", [
    (80, 120, "2.975 1.975 0.1 0.05", "4.475 0 0", "0 0 0"),  # the heightfield course's
    (7, 11, "0.5 0.3 0.2 0.05", "0.1 -0.2 0.05", "0 0 0"),
    (13, 6, "0.4 0.7 0.15 0.1", "0 0 0.2", "10 -20 35"),      # nrow > ncol, rotated
])
def test_equals_mj_ray_hfield_bit_for_bit(nrow, ncol, size, pos, euler):
    """Rays from above, beside (through the side walls) and below the field, downward fans
    and random directions: every distance equals MuJoCo's, hits and misses alike."""
    model, data = field_model(nrow, ncol, size, pos, euler, seed=nrow)
    half = model.hfield_size[0]
    rng = np.random.default_rng(0)
    hits = 0
    for trial in range(60):
        origin = data.geom_xpos[0] + np.array([rng.uniform(-1.3, 1.3) * half[0],
                                               rng.uniform(-1.3, 1.3) * half[1],
                                               rng.uniform(-0.1, 0.6)])
        if trial % 2:
            dirs = rng.normal(size=(64, 3))
        else:
            dirs = np.column_stack([rng.uniform(-0.3, 1.0, 64), rng.uniform(-0.8, 0.8, 64),
                                    -np.ones(64)])
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        expected = np.array([mujoco.mj_rayHfield(model, data, 0, origin, v) for v in dirs])
        np.testing.assert_array_equal(cast(model, data, origin, dirs), expected)
        hits += int(np.sum(expected >= 0))
    assert hits > 1000


def test_flat_field_reads_its_height():
    """Samples of 0.5 on a field 0.2 m high: a vertical ray from 1 m meets it at 0.1 m."""
    model, data = field_model(5, 5, "0.5 0.5 0.2 0.05", "0 0 0", "0 0 0", seed=0)
    model.hfield_data[:] = 0.5
    down = np.array([[0.0, 0.0, -1.0], [0.3, 0.1, -1.0]])
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    dist = cast(model, data, np.array([0.1, 0.05, 1.0]), down)
    np.testing.assert_allclose(dist * -down[:, 2], [0.9, 0.9], atol=1e-12)
    missed = cast(model, data, np.array([2.0, 0.0, 1.0]), down[:1])
    np.testing.assert_array_equal(missed, [-1.0])


def test_bad_buffers_are_named():
    model, data = field_model(5, 5, "0.5 0.5 0.2 0.05", "0 0 0", "0 0 0", seed=0)
    dirs, out = np.zeros((4, 3)), np.empty(4)
    args = (model.hfield_data, 5, 5, model.hfield_size[0].copy(), data.geom_xpos[0].copy(),
            data.geom_xmat[0].copy(), np.zeros(3))
    with pytest.raises(ValueError, match="dirs"):
        _hfield_rays.distances(*args, np.zeros((3, 3)), out)
    with pytest.raises(ValueError, match="samples"):
        _hfield_rays.distances(model.hfield_data[:20], *args[1:], dirs, out)
    with pytest.raises(ValueError, match="2 x 2 samples"):
        _hfield_rays.distances(model.hfield_data[:5], 1, 5, *args[3:], dirs, out)
