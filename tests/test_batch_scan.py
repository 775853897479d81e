"""The batch's compiled ray caster against each sub-env's own `mj_multiRay` scan: bit for bit."""

import mujoco
import numpy as np
import pytest

import loco_suite
from loco_suite.walkers.batch_scan import BatchRayCaster

NUM_ENVS = 4


def envs_with_flying_cubes(task: str) -> list:
    """`task` a few steps in, each env's cube thrown (slowly) and still in the air."""
    envs = []
    for seed in range(NUM_ENVS):
        env = loco_suite.load("a1", task, seed=seed,
                              thrown_objects={"trigger_time_s": (0.0,), "speed_mps": 2.0})
        env.reset()
        for _ in range(3):
            env.step(np.zeros(12))
        envs.append(env)
    return envs


class CountingScanner:
    """A scanner that counts the `cast` calls made through it (the batch's fallback)."""

    def __init__(self, scanner) -> None:
        self._scanner, self.calls = scanner, 0

    def __getattr__(self, name: str):
        return getattr(self._scanner, name)

    def cast(self, *args) -> None:
        self.calls += 1
        self._scanner.cast(*args)


def caster_of(envs: list, scanners: list | None = None) -> BatchRayCaster:
    return BatchRayCaster(scanners or [env.task.walker.scanner for env in envs],
                          [env.physics.model.ptr for env in envs],
                          [env.physics.data.ptr for env in envs])


def assert_same_as_scanners(envs: list, caster: BatchRayCaster, base: np.ndarray,
                            yaw: np.ndarray) -> np.ndarray:
    """Casts the batch and each scanner alone; returns the batch's geom ids."""
    geom_id, dist = np.full((NUM_ENVS, 192), -7, np.int32), np.zeros((NUM_ENVS, 192))
    caster.cast(base, yaw, np.ones(NUM_ENVS, bool), geom_id, dist)
    for i, env in enumerate(envs):
        ref_id, ref_dist = np.empty(192, np.int32), np.empty(192)
        env.task.walker.scanner.cast(env.physics.model.ptr, env.physics.data.ptr, base[i],
                                     float(yaw[i]), ref_id, ref_dist)
        np.testing.assert_array_equal(geom_id[i], ref_id)
        np.testing.assert_array_equal(dist[i], ref_dist)
    return geom_id


@pytest.mark.parametrize("task", ["flat_trot", "stairs_trot", "hurdles_trot", "platforms_trot",
                                  "curriculum_trot", "heightfield_trot", "mixed_trot"])
def test_batch_equals_each_scanner_bit_for_bit(task):
    """Over random poses, yaws and heights (on the course and off it), and 13.5 m from the
    ground plane's centre (past the scan's cutoff, which `mj_multiRay` does not apply to the
    plane), every ray's geom and distance equal the sub-env's own scan."""
    envs = envs_with_flying_cubes(task)
    caster = caster_of(envs)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(40):
        base = np.column_stack([rng.uniform(-1.0, 14.0, NUM_ENVS),
                                rng.uniform(-2.0, 2.0, NUM_ENVS),
                                rng.uniform(0.02, 0.6, NUM_ENVS)])
        yaw = rng.uniform(-np.pi, np.pi, NUM_ENVS)
        seen |= set(assert_same_as_scanners(envs, caster, base, yaw).ravel().tolist())
    model, data = envs[0].physics.model.ptr, envs[0].physics.data.ptr
    plane = int(np.flatnonzero(model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)[0])
    far = data.geom_xpos[plane] + np.array([13.5, 0.0, 0.3])  # 13.5 m > the cutoff + rbound 0
    base = np.tile(far, (NUM_ENVS, 1))
    far_ids = assert_same_as_scanners(envs, caster, base, np.zeros(NUM_ENVS))
    assert np.all(far_ids == plane)
    kinds = {int(model.geom_type[g]) for g in seen if g >= 0}
    if task in ("stairs_trot", "hurdles_trot", "platforms_trot", "curriculum_trot"):
        assert int(mujoco.mjtGeom.mjGEOM_BOX) in kinds


def test_height_fields_are_cast_in_c_without_the_scanner():
    """On the heightfield course the batch casts the field with `_fan_rays` (the scanner is
    never called), bit for bit as the scanner, on the course and on its run-up."""
    envs = envs_with_flying_cubes("heightfield_trot")
    scanners = [CountingScanner(env.task.walker.scanner) for env in envs]
    caster = caster_of(envs, scanners)
    for x_m in (-1.0, 1.5, 3.0, 7.5):
        base = np.tile([x_m, 0.0, 0.3], (NUM_ENVS, 1))
        assert_same_as_scanners(envs, caster, base, np.zeros(NUM_ENVS))
    assert sum(s.calls for s in scanners) == 0


def test_thrown_cube_under_the_fan_is_seen_as_mujoco_sees_it():
    """With the head above each flying cube, rays hit the (rotated, moving) cube, with the
    same geom and distance as `mj_multiRay`."""
    envs = envs_with_flying_cubes("flat_trot")
    caster = caster_of(envs)
    cubes = []
    for env in envs:
        model = env.physics.model.ptr
        moving = np.flatnonzero((model.body_weldid[model.geom_bodyid] != 0)
                                & (model.geom_type == mujoco.mjtGeom.mjGEOM_BOX)
                                & (model.geom_group == 0))
        cubes.append(int(moving[0]))
    rng = np.random.default_rng(1)
    hits = 0
    for _ in range(20):
        yaw = rng.uniform(-np.pi, np.pi, NUM_ENVS)
        centre = np.array([env.physics.data.ptr.geom_xpos[g]
                           for env, g in zip(envs, cubes, strict=True)])
        ahead = 0.37 + rng.uniform(-0.1, 0.1, NUM_ENVS)  # the grid's centre over the cube
        base = centre - ahead[:, None] * np.column_stack([np.cos(yaw), np.sin(yaw),
                                                          np.zeros(NUM_ENVS)])
        base[:, 2] = centre[:, 2] + rng.uniform(0.1, 0.3, NUM_ENVS)
        geom_id = assert_same_as_scanners(envs, caster, base, yaw)
        hits += sum(int(np.sum(geom_id[i] == g)) for i, g in enumerate(cubes))
    assert hits > 500


def test_reset_rereads_the_terrain():
    """After new episodes move the curriculum's boxes, `reset(i)` makes the batch see them."""
    envs = envs_with_flying_cubes("curriculum_trot")
    caster = caster_of(envs)
    rng = np.random.default_rng(2)
    for _ in range(3):
        for i, env in enumerate(envs):
            env.reset()
            caster.reset(i)
        base = np.column_stack([rng.uniform(0.5, 6.0, NUM_ENVS), rng.uniform(-0.3, 0.3, NUM_ENVS),
                                np.full(NUM_ENVS, 0.3)])
        assert_same_as_scanners(envs, caster, base, rng.uniform(-0.3, 0.3, NUM_ENVS))
