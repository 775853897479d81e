"""The compiled fan casts against MuJoCo's own ray functions: the same numbers."""

import mujoco
import numpy as np
import pytest

from loco_suite.walkers import _fan_rays

FIELD_XML = """
<mujoco>
  <asset><hfield name="field" nrow="{nrow}" ncol="{ncol}" size="{size}"/></asset>
  <worldbody>
    <geom name="field" type="hfield" hfield="field" pos="{pos}" euler="{euler}"/>
  </worldbody>
</mujoco>
"""

BOXES_XML = """
<mujoco>
  <worldbody>
    <geom type="plane" size="0 0 1"/>
    <geom type="plane" size="0.4 0.3 1" pos="0.2 0.1 0.05" euler="5 0 0"/>
    <geom type="box" size="0.1 0.2 0.05" pos="0.3 0 0.05"/>
    <geom type="box" size="0.1 0.2 0.05" pos="0.3 0 0.05"/>
    <geom type="box" size="0.05 0.3 0.08" pos="0.5 0.1 0.08" euler="0 0 30"/>
    <geom type="box" size="0.2 0.2 0.02" pos="0.1 -0.3 0.1" euler="20 -10 45"/>
    <geom type="box" size="1 1 0.3" pos="3 0 0.3"/>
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


def cast_field(model, data, origin: np.ndarray, dirs: np.ndarray, geom: int = 0):
    """`_fan_rays.hfield` from "no hit yet": (geom ids, distances)."""
    nrow, ncol = int(model.hfield_nrow[0]), int(model.hfield_ncol[0])
    geom_id, dist = np.full(len(dirs), -1, np.int32), np.full(len(dirs), -1.0)
    _fan_rays.hfield(model.hfield_data, nrow, ncol, model.hfield_size[0].copy(),
                     data.geom_xpos[0].copy(), data.geom_xmat[0].copy(), geom, origin,
                     np.ascontiguousarray(dirs), geom_id, dist)
    return geom_id, dist


def random_rays(rng, centre: np.ndarray, half_xy: np.ndarray, trial: int) -> tuple:
    """An origin around `centre` (above, beside or below) and 64 unit rays: a downward fan
    on even trials, random directions on odd ones."""
    origin = centre + np.array([rng.uniform(-1.3, 1.3) * half_xy[0],
                                rng.uniform(-1.3, 1.3) * half_xy[1], rng.uniform(-0.1, 0.6)])
    if trial % 2:
        dirs = rng.normal(size=(64, 3))
    else:
        dirs = np.column_stack([rng.uniform(-0.3, 1.0, 64), rng.uniform(-0.8, 0.8, 64),
                                -np.ones(64)])
    return origin, dirs / np.linalg.norm(dirs, axis=1, keepdims=True)


@pytest.mark.parametrize("nrow, ncol, size, pos, euler", [
    (80, 120, "2.975 1.975 0.1 0.05", "4.475 0 0", "0 0 0"),  # the heightfield course's
    (7, 11, "0.5 0.3 0.2 0.05", "0.1 -0.2 0.05", "0 0 0"),
    (13, 6, "0.4 0.7 0.15 0.1", "0 0 0.2", "10 -20 35"),      # nrow > ncol, rotated
])
def test_hfield_equals_mj_ray_hfield_bit_for_bit(nrow, ncol, size, pos, euler):
    """Rays from above, beside (through the side walls) and below the field, downward fans
    and random directions: every distance equals MuJoCo's, hits and misses alike."""
    model, data = field_model(nrow, ncol, size, pos, euler, seed=nrow)
    rng = np.random.default_rng(0)
    hits = 0
    for trial in range(60):
        origin, dirs = random_rays(rng, data.geom_xpos[0], model.hfield_size[0], trial)
        expected = np.array([mujoco.mj_rayHfield(model, data, 0, origin, v) for v in dirs])
        geom_id, dist = cast_field(model, data, origin, dirs)
        np.testing.assert_array_equal(dist, expected)
        np.testing.assert_array_equal(geom_id, np.where(expected >= 0, 0, -1))
        hits += int(np.sum(expected >= 0))
    assert hits > 1000


@pytest.mark.parametrize("nrow, ncol, size, pos, euler, levels", [
    (80, 120, "2.975 1.975 0.1 0.05", "4.475 0 0", "0 0 0", 0),  # the heightfield course's
    (13, 6, "0.4 0.7 0.15 0.1", "0 0 0.2", "10 -20 35", 0),      # rotated
    (9, 9, "0.2 0.2 0.1 0.05", "0 0 0", "0 0 0", 3),             # plateaus: 4 heights
])
def test_descending_rays_on_grid_lines_equal_mj_ray_hfield(nrow, ncol, size, pos, euler, levels):
    """The descending rays' short path (`descending_hit`) at its edge cases: heads over grid
    lines and vertices or beside the field, straight-down rays and ones 1e-9 off, rays along
    the squares' diagonals (both triangles tie), plateaus of equal heights. Every distance is
    MuJoCo's."""
    model, data = field_model(nrow, ncol, size, pos, euler, seed=nrow)
    rng = np.random.default_rng(1)
    if levels:
        model.hfield_data[:] = np.round(rng.uniform(0, 1, nrow * ncol) * levels) / levels
    half = model.hfield_size[0]
    dx, dy = 2 * half[0] / (ncol - 1), 2 * half[1] / (nrow - 1)
    mat = data.geom_xmat[0].reshape(3, 3)
    for trial in range(100):
        head = np.array([rng.uniform(-half[0], half[0]), rng.uniform(-half[1], half[1]),
                         half[2] + rng.uniform(1e-7, 0.5)])
        if trial % 3 == 0:
            head[0] = -half[0] + dx * rng.integers(0, ncol)
        if trial % 4 == 0:
            head[1] = -half[1] + dy * rng.integers(0, nrow)
        if trial % 7 == 0:  # beside the field: rays that miss it, pass its edge or reach it
            head[trial % 2] = rng.choice([-1, 1]) * half[trial % 2] * rng.uniform(1.0, 1.5)
        down = -rng.uniform(0.01, 1.0, 32)
        local = [np.tile([0.0, 0.0, -1.0], (32, 1)),
                 np.column_stack([rng.uniform(-1e-9, 1e-9, (32, 2)), -np.ones(32)]),
                 np.column_stack([np.full(32, dx), np.full(32, dy), down]),
                 np.column_stack([rng.choice([-dx, 0, dx], 32), rng.choice([-dy, 0, dy], 32),
                                  down]),
                 np.column_stack([rng.uniform(-1, 1, (32, 2)), down])][trial % 5]
        dirs = local @ mat.T
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        origin = data.geom_xpos[0] + mat @ head
        expected = np.array([mujoco.mj_rayHfield(model, data, 0, origin, v) for v in dirs])
        _, dist = cast_field(model, data, origin, dirs)
        np.testing.assert_array_equal(dist, expected)


def test_hfield_keeps_the_nearer_hit():
    """Merging into earlier hits: a nearer one stays, a farther one is replaced, and at an
    equal distance the lower geom id wins."""
    model, data = field_model(5, 5, "0.5 0.5 0.2 0.05", "0 0 0", "0 0 0", seed=0)
    model.hfield_data[:] = 0.5  # the surface at 0.1 m: 0.9 m below a head at 1 m
    origin, down = np.array([0.1, 0.05, 1.0]), np.tile([0.0, 0.0, -1.0], (4, 1))
    geom_id = np.array([3, 3, 9, 1], np.int32)
    dist = np.array([0.5, 1.5, 0.9, 0.9])
    _fan_rays.hfield(model.hfield_data, 5, 5, model.hfield_size[0].copy(),
                     data.geom_xpos[0].copy(), data.geom_xmat[0].copy(), 7, origin, down,
                     geom_id, dist)
    np.testing.assert_allclose(dist, [0.5, 0.9, 0.9, 0.9], atol=1e-12)
    np.testing.assert_array_equal(geom_id, [3, 7, 7, 1])


def test_flat_field_reads_its_height():
    """Samples of 0.5 on a field 0.2 m high: a ray from 1 m meets it 0.9 m lower."""
    model, data = field_model(5, 5, "0.5 0.5 0.2 0.05", "0 0 0", "0 0 0", seed=0)
    model.hfield_data[:] = 0.5
    down = np.array([[0.0, 0.0, -1.0], [0.3, 0.1, -1.0]])
    down /= np.linalg.norm(down, axis=1, keepdims=True)
    _, dist = cast_field(model, data, np.array([0.1, 0.05, 1.0]), down)
    np.testing.assert_allclose(dist * -down[:, 2], [0.9, 0.9], atol=1e-12)
    geom_id, missed = cast_field(model, data, np.array([2.0, 0.0, 1.0]), down[:1])
    np.testing.assert_array_equal(missed, [-1.0])
    np.testing.assert_array_equal(geom_id, [-1])


def test_primitives_equal_mj_multi_ray_bit_for_bit():
    """Planes (one finite, tilted) and boxes (two identical, rotated ones, one a fan starts
    inside), fans of three sub-envs at once, at random yaws, on and off the boxes: every ray's
    geom and distance equal `mj_multiRay`'s, the culled boxes included."""
    model = mujoco.MjModel.from_xml_string(BOXES_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    num_geoms, fans, rays = model.ngeom, 3, 64
    kinds = np.where(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE, 0, 1).astype(np.int32)
    rotation = data.geom_xmat.reshape(-1, 3, 3)
    centre = data.geom_xpos + np.einsum("gij,gj->gi", rotation, model.geom_aabb[:, :3])
    half = np.einsum("gij,gj->gi", np.abs(rotation), model.geom_aabb[:, 3:])
    slopes = np.array([-0.3, 1.0, -0.8, 0.8])  # x_lo, x_hi, y_lo, y_hi per metre of descent
    per_fan = {name: np.tile(value, (fans,) + (1,) * value.ndim) for name, value in (
        ("ids", np.arange(num_geoms, dtype=np.int32)), ("kinds", kinds),
        ("pos", data.geom_xpos), ("mat", data.geom_xmat), ("size", model.geom_size),
        ("low", centre - half), ("high", centre + half))}
    rng = np.random.default_rng(3)
    hits = set()
    for _ in range(40):
        origins = np.column_stack([rng.uniform(-1.0, 4.0, fans), rng.uniform(-1.0, 1.0, fans),
                                   rng.uniform(0.05, 0.7, fans)])
        origins[0] = [rng.uniform(2.2, 3.8), rng.uniform(-0.8, 0.8), 0.4]  # inside the last box
        yaw = rng.uniform(-np.pi, np.pi, fans)
        local = np.stack([rng.uniform(*slopes[:2], (fans, rays)),
                          rng.uniform(*slopes[2:], (fans, rays)), -np.ones((fans, rays))], -1)
        c, s_ = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
        dirs = np.stack([c * local[..., 0] - s_ * local[..., 1],
                         s_ * local[..., 0] + c * local[..., 1], local[..., 2]], -1)
        dirs /= np.linalg.norm(dirs, axis=-1, keepdims=True)
        geom_id, dist = np.empty((fans, rays), np.int32), np.empty((fans, rays))
        _fan_rays.primitives(origins, dirs, np.column_stack([np.cos(yaw), np.sin(yaw)]), slopes,
                             *per_fan.values(), geom_id, dist)
        for i in range(fans):
            ref_id, ref_dist = np.empty(rays, np.int32), np.empty(rays)
            mujoco.mj_multiRay(model, data, origins[i], dirs[i].ravel(), None, 1, -1, ref_id,
                               ref_dist, None, rays, 100.0)
            np.testing.assert_array_equal(geom_id[i], ref_id)
            np.testing.assert_array_equal(dist[i], ref_dist)
            hits |= set(ref_id.tolist())
    assert hits >= set(range(num_geoms)) - {3}  # geom 3 ties with geom 2: 2 wins


def test_bad_buffers_are_named():
    model, data = field_model(5, 5, "0.5 0.5 0.2 0.05", "0 0 0", "0 0 0", seed=0)
    ids, out = np.full(4, -1, np.int32), np.full(4, -1.0)
    head = (model.hfield_data, 5, 5, model.hfield_size[0].copy(), data.geom_xpos[0].copy(),
            data.geom_xmat[0].copy(), 0, np.zeros(3))
    with pytest.raises(ValueError, match="dirs"):
        _fan_rays.hfield(*head, np.zeros((3, 3)), ids, out)
    with pytest.raises(ValueError, match="geom_id"):
        _fan_rays.hfield(*head, np.zeros((4, 3)), ids[:3], out)
    with pytest.raises(ValueError, match="samples"):
        _fan_rays.hfield(model.hfield_data[:20], *head[1:], np.zeros((4, 3)), ids, out)
    with pytest.raises(ValueError, match="2 x 2 samples"):
        _fan_rays.hfield(model.hfield_data[:5], 1, 5, *head[3:], np.zeros((4, 3)), ids, out)
    one = np.zeros((1, 2, 3))
    with pytest.raises(ValueError, match="mat"):
        _fan_rays.primitives(np.zeros((1, 3)), np.zeros((1, 4, 3)), np.zeros((1, 2)),
                             np.zeros(4), np.zeros((1, 2), np.int32), np.zeros((1, 2), np.int32),
                             one, one, one, one, one, np.zeros((1, 4), np.int32), np.zeros((1, 4)))


def test_hfields_casts_each_pair_as_hfield():
    """The batch's one call for (fan, field) pairs: three fans, two fields (one rotated), the
    middle fan in none and the last in both: the same geoms and distances as `hfield` pair
    by pair, merged into earlier hits."""
    fields = [field_model(80, 120, "2.975 1.975 0.1 0.05", "4.475 0 0", "0 0 0", seed=3),
              field_model(13, 6, "0.4 0.7 0.15 0.1", "4.0 0 0.05", "10 -20 35", seed=4)]
    rng = np.random.default_rng(2)
    origins = np.array([[3.0, 0.2, 0.4], [9.0, 0.0, 0.4], [4.1, -0.1, 0.5]])
    dirs = np.stack([random_rays(rng, origins[i], np.array([0.0, 0.0]), 0)[1]
                     for i in range(3)])
    fans, which = np.array([0, 2, 2], np.int32), [0, 0, 1]
    start_ids = np.where(rng.uniform(size=(3, 64)) < 0.3, 5, -1).astype(np.int32)
    start = np.where(start_ids >= 0, rng.uniform(0.2, 0.6, (3, 64)), -1.0)
    expected_ids, expected = start_ids.copy(), start.copy()
    for fan, k in zip(fans, which, strict=True):
        model, data = fields[k]
        _fan_rays.hfield(model.hfield_data, int(model.hfield_nrow[0]), int(model.hfield_ncol[0]),
                         model.hfield_size[0].copy(), data.geom_xpos[0].copy(),
                         data.geom_xmat[0].copy(), 7 + k, origins[fan], dirs[fan],
                         expected_ids[fan], expected[fan])
    grids = np.array([[fields[k][0].hfield_nrow[0], fields[k][0].hfield_ncol[0], 7 + k]
                      for k in which], np.int32)
    poses = np.array([np.concatenate([fields[k][0].hfield_size[0], fields[k][1].geom_xpos[0],
                                      fields[k][1].geom_xmat[0]]) for k in which])
    ids, dist = start_ids.copy(), start.copy()
    _fan_rays.hfields([fields[k][0].hfield_data for k in which], grids, poses, fans, origins,
                      dirs, ids, dist)
    np.testing.assert_array_equal(dist, expected)
    np.testing.assert_array_equal(ids, expected_ids)
    assert np.any(ids[0] == 7) and np.any(ids[2] == 8) and np.all(ids[1] == start_ids[1])
    with pytest.raises(ValueError, match="expected 3 buffers"):
        _fan_rays.hfields([], grids, poses, fans, origins, dirs, ids, dist)
    with pytest.raises(ValueError, match="not one of the 3 fans"):
        _fan_rays.hfields([fields[k][0].hfield_data for k in which], grids, poses,
                          np.array([0, 2, 3], np.int32), origins, dirs, ids, dist)
    with pytest.raises(ValueError, match="samples"):
        _fan_rays.hfields([fields[1][0].hfield_data] * 3, grids, poses, fans, origins, dirs,
                          ids, dist)


def test_hfields_culls_pairs_out_of_reach_and_skips_fans_of_minus_one():
    """With the fans' yaw, the ray grid's slopes and each field's world box, a pair out of
    the fan's reach is not cast (here: its box moved beyond the fan); in reach, the same
    bits as without culling; fan -1 skips a pair."""
    from loco_suite.walkers.heightmap import HeightmapScanner

    scanner = HeightmapScanner()
    model, data = field_model(80, 120, "2.975 1.975 0.1 0.05", "4.475 0 0", "0 0 0", seed=3)
    origins = np.array([[3.0, 0.2, 0.4], [3.2, -0.1, 0.45]])
    yaw = np.array([0.1, -0.2])
    cos_sin = np.column_stack([np.cos(yaw), np.sin(yaw)])
    local = scanner.dirs_local_xy  # the fans' rays, turned by each yaw
    dirs = np.empty((2, local.shape[0], 3))
    dirs[..., 0] = local[:, 0] * cos_sin[:, :1] - local[:, 1] * cos_sin[:, 1:]
    dirs[..., 1] = local[:, 0] * cos_sin[:, 1:] + local[:, 1] * cos_sin[:, :1]
    dirs[..., 2] = scanner.directions_local[:, 2]
    grid = np.array([[model.hfield_nrow[0], model.hfield_ncol[0], 7]], np.int32)
    pose = np.concatenate([model.hfield_size[0], data.geom_xpos[0], data.geom_xmat[0]])[None]
    size, centre = model.hfield_size[0], data.geom_xpos[0]  # an unrotated field's world box
    low, high = centre - [size[0], size[1], size[3]], centre + [size[0], size[1], size[2]]
    slopes = np.array(scanner.slope_box)

    def cast(fans, bounds=None):
        ids, dist = np.full((2, dirs.shape[1]), -1, np.int32), np.full((2, dirs.shape[1]), -1.0)
        extra = () if bounds is None else (cos_sin, slopes, np.repeat(bounds[None], len(fans), 0))
        _fan_rays.hfields([model.hfield_data] * len(fans), np.repeat(grid, len(fans), 0),
                          np.repeat(pose, len(fans), 0), np.array(fans, np.int32), origins,
                          dirs, ids, dist, *extra)
        return ids, dist

    plain = cast([0, 1])
    assert np.any(plain[0] == 7)
    culled = cast([0, 1], np.concatenate([low, high]))
    np.testing.assert_array_equal(culled[1], plain[1])
    np.testing.assert_array_equal(culled[0], plain[0])
    far = cast([0, 1], np.concatenate([low + [20.0, 0, 0], high + [20.0, 0, 0]]))
    assert np.all(far[0] == -1) and np.all(far[1] == -1)
    skipped = cast([-1, 1])
    assert np.all(skipped[0][0] == -1)
    np.testing.assert_array_equal(skipped[0][1], plain[0][1])
    with pytest.raises(ValueError, match="bounds"):
        cast([0, 1], np.zeros(3))
