"""The policy observation's layout, in one table: key, shape, history, noise and mirror.

`POLICY_OBSERVATION`: the paper's 268 floats (76 proprioceptive, 192 rays), then any rear
heightmap; observation assembly, noise, `agents.symmetry` mirrors and manifests all read it.
History is newest first in the flat vector; `mirror` maps one step under y -> -y.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from loco_suite.tasks.actions import JOINTS_PER_LEG, NUM_JOINTS, NUM_LEGS
from loco_suite.tasks.cpg import DEFAULT_LOOKAHEADS, LEG_NAMES
from loco_suite.walkers.ray_grid import RayGridConfig, rear_ray_grid

WALKER_PREFIX = "a1/"
HISTORY_STEPS = 3

# Keys of the dm_env observation dict (composer prefixes walker observables with "a1/").
BASE_LINEAR_VELOCITY = WALKER_PREFIX + "base_linear_velocity"
JOINT_ANGLES = WALKER_PREFIX + "joints_pos"
HEIGHTMAP = WALKER_PREFIX + "heightmap"
REAR_HEIGHTMAP = WALKER_PREFIX + "rear_heightmap"
FOOT_CONTACTS = WALKER_PREFIX + "foot_contacts"
IMU = "imu"
REFERENCE_CONTACTS = "reference_contacts"
TARGET_DISPLACEMENT = "target_displacement"
COMMAND = "command"
FOOT_CONTACT_FORCE_N = 1e-6
"""A foot counts as in stance when its touch sensor reads more than this normal force."""
GROUND_FRACTION = "ground_fraction"
"""Not an observable: the task's `ground_fraction` (the privileged group reads it)."""

MIRROR_LEG = tuple(LEG_NAMES.index(leg[0] + {"R": "L", "L": "R"}[leg[1]]) for leg in LEG_NAMES)
"""For each leg (FR, FL, RR, RL) the index of its mirror image: (1, 0, 3, 2)."""


@dataclass(frozen=True)
class Mirror:
    """How one step of a field maps under the left-right mirror (y -> -y).
    Image entry e is ``signs[e] * value[source[e]]``; `signs` cycle over the last axis."""

    text: str
    signs: tuple[float, ...] = ()
    leg_block: int = 0
    """> 0: last-axis leg blocks of this size, swapped FR <-> FL and RR <-> RL."""
    flip_rows: bool = False
    """The first axis (a ray grid's y, ascending) reverses."""


@dataclass(frozen=True)
class ObservationField:
    """One field of the flat vector: `history` steps of `shape` each (row-major)."""

    key: str
    shape: tuple[int, ...] | None
    """One step's shape; None for the rear heightmap, whose grid the task picks."""
    units: str
    mirror: Mirror
    history: int = 1
    noise: tuple[str, ...] = ()
    """`NoiseConfig` std fields per last-axis entry, cycled; empty: no noise."""
    optional: bool = False
    """Present only where the task observes it."""

    @property
    def step_size(self) -> int:
        return math.prod(self.shape)

    @property
    def size(self) -> int:
        return self.history * self.step_size


def _grid_shape(grid: RayGridConfig) -> tuple[int, int]:
    """A ray grid's readings as (num_y, num_x): y-major, y ascending (`grid_points_local`)."""
    return grid.num_y, grid.num_x


_GRID_MIRROR = Mirror("heightmap rows mirrored (y -> -y of a y-ascending grid)", flip_rows=True)

POLICY_OBSERVATION: tuple[ObservationField, ...] = (
    ObservationField(BASE_LINEAR_VELOCITY, (3,), "m/s, yaw frame (x, y, z)",
                     Mirror("lateral velocity negated", signs=(1.0, -1.0, 1.0))),
    ObservationField(IMU, (5,), "rad (roll, pitch), rad/s (roll, pitch, yaw rates; body)",
                     Mirror("roll, roll rate and yaw rate negated",
                            signs=(-1.0, 1.0, -1.0, 1.0, -1.0)),
                     history=HISTORY_STEPS,
                     noise=("roll_pitch_rad",) * 2 + ("angular_velocity_radps",) * 3),
    ObservationField(JOINT_ANGLES, (NUM_JOINTS,), "rad (hip, thigh, calf of FR, FL, RR, RL)",
                     Mirror("legs swap FR <-> FL, RR <-> RL; hip abduction negated",
                            signs=(-1.0, 1.0, 1.0), leg_block=JOINTS_PER_LEG),
                     history=HISTORY_STEPS, noise=("joint_angle_rad",)),
    ObservationField(REFERENCE_CONTACTS, (len(DEFAULT_LOOKAHEADS), NUM_LEGS),
                     f"+1 stance / -1 swing; rows: {DEFAULT_LOOKAHEADS} control steps ahead, "
                     f"columns: {', '.join(LEG_NAMES)}",
                     Mirror("legs swap FR <-> FL, RR <-> RL", leg_block=1)),
    ObservationField(TARGET_DISPLACEMENT, (2,), "m, yaw frame (x, y)",
                     Mirror("lateral displacement negated", signs=(1.0, -1.0))),
    ObservationField(HEIGHTMAP, _grid_shape(RayGridConfig()), "m (head height above the hit)",
                     _GRID_MIRROR, noise=("heightmap_m",)),
    ObservationField(REAR_HEIGHTMAP, None, "m (head height above the hit)", _GRID_MIRROR,
                     noise=("heightmap_m",), optional=True),
)
"""The policy vector's fields in order (the rear heightmap's shape set by `policy_fields`)."""

PAPER_OBSERVATION: tuple[ObservationField, ...] = tuple(
    f for f in POLICY_OBSERVATION if not f.optional)
"""The paper's 268 floats (`paper_observation`)."""

PRIVILEGED_OBSERVATION: tuple[ObservationField, ...] = (
    ObservationField(FOOT_CONTACTS, (NUM_LEGS,), "+1 contact / -1 none",
                     Mirror("legs swap FR <-> FL, RR <-> RL", leg_block=1)),
    ObservationField(GROUND_FRACTION, (NUM_LEGS,), "fraction of the last step's substeps",
                     Mirror("legs swap FR <-> FL, RR <-> RL", leg_block=1)),
    ObservationField(COMMAND, (5,), "Hz, m/s, m, 1, gait index",
                     Mirror("lateral target negated", signs=(1.0, 1.0, -1.0, 1.0, 1.0))),
)
"""The critic's "privileged" group (`agents.observation_groups`): what simulation knows."""

_FIELDS = {f.key: f for f in POLICY_OBSERVATION + PRIVILEGED_OBSERVATION}


def field(key: str) -> ObservationField:
    """The table's row of `key`."""
    return _FIELDS[key]


def policy_fields(rear_heightmap: bool | str | RayGridConfig | None = False
                  ) -> tuple[ObservationField, ...]:
    """The policy vector's fields for a task's `rear_heightmap` (False, True, "hips",
    "body", or a grid): the paper's 268 floats, then the rear grid's readings."""
    if isinstance(rear_heightmap, RayGridConfig):
        grid = rear_heightmap
    else:
        grid = None if rear_heightmap is None else rear_ray_grid(rear_heightmap)
    if grid is None:
        return PAPER_OBSERVATION
    return PAPER_OBSERVATION + (replace(field(REAR_HEIGHTMAP), shape=_grid_shape(grid)),)


def flat_size(fields: tuple[ObservationField, ...]) -> int:
    """Floats in the flat vector of `fields` (268, 332 or 380 for the policy's)."""
    return sum(f.size for f in fields)


def field_slices(fields: tuple[ObservationField, ...]) -> dict[str, slice]:
    """Each field's slice of the flat vector."""
    slices, start = {}, 0
    for f in fields:
        slices[f.key] = slice(start, start + f.size)
        start += f.size
    return slices


def proprioceptive_size() -> int:
    """Floats before the front heightmap in the policy vector (76): the encoder's split."""
    return field_slices(PAPER_OBSERVATION)[HEIGHTMAP].start


def policy_size(rear_heightmap: bool | str | RayGridConfig | None = False) -> int:
    """`flat_size` of `policy_fields(rear_heightmap)`."""
    return flat_size(policy_fields(rear_heightmap))


def one_world(observation: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One env's dm_env observation as that of n = 1 worlds: each entry with a leading axis."""
    return {key: np.asarray(value)[None] for key, value in observation.items()}


def flatten(observation: Mapping[str, np.ndarray],
            fields: tuple[ObservationField, ...]) -> np.ndarray:
    """(n, flat_size) float64: `fields` of an observation dict whose entries have a leading
    axis of n, each flattened, histories reversed to newest first; an `optional` field
    absent from `observation` is left out."""
    present = [f for f in fields if not (f.optional and f.key not in observation)]
    n = len(observation[present[0].key])
    parts = []
    for f in present:
        value = np.asarray(observation[f.key])
        if f.history > 1:  # composer keeps the newest step last
            value = value[:, ::-1]
        parts.append(np.asarray(value, np.float64).reshape(n, -1))
    return np.concatenate(parts, axis=1)


def noise_std(key: str, noise) -> np.ndarray:
    """The sensor noise's std of `key`'s entries (last axis, broadcast) under a
    `NoiseConfig`: scale x its per-entry fields; all zeros where the field has no noise."""
    names = field(key).noise
    if not names:
        return np.zeros(1)
    return noise.noise_scale * np.array([getattr(noise, name) for name in names])


def step_mirror_maps(f: ObservationField) -> tuple[np.ndarray, np.ndarray]:
    """(source index, sign) of each entry of one step of `f` in its mirror image."""
    mirror, shape = f.mirror, f.shape
    index = np.arange(f.step_size).reshape(shape)
    if mirror.flip_rows:
        index = index[::-1]
    if mirror.leg_block:
        if shape[-1] != NUM_LEGS * mirror.leg_block:
            raise ValueError(f"{f.key}: last axis {shape[-1]} is not {NUM_LEGS} legs of "
                             f"{mirror.leg_block}")
        blocks = index.reshape(*shape[:-1], NUM_LEGS, mirror.leg_block)
        index = blocks[..., list(MIRROR_LEG), :].reshape(shape)
    signs = np.ones(shape)
    if mirror.signs:
        signs = signs * np.resize(np.array(mirror.signs), shape[-1])
    return index.ravel(), signs.ravel()


def mirror_maps(fields: tuple[ObservationField, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(source index, sign) of each entry of the flat vector of `fields` in its mirror
    image: ``image = vector[index] * signs``."""
    index, signs, start = [], [], 0
    for f in fields:
        step_index, step_signs = step_mirror_maps(f)
        for _ in range(f.history):
            index.append(start + step_index)
            signs.append(step_signs)
            start += f.step_size
    return np.concatenate(index), np.concatenate(signs)


def input_schema(rear_heightmap: bool | str | RayGridConfig | None = False) -> list[dict]:
    """The policy input's layout as JSON: for each field its key, shape in the vector
    ([history, *step] where it has history, the newest step first), history, offset, size
    and units."""
    slices = field_slices(fields := policy_fields(rear_heightmap))
    return [{"key": f.key,
             "shape": ([f.history] if f.history > 1 else []) + list(f.shape),
             "history": f.history, "offset": slices[f.key].start, "size": f.size,
             "units": f.units}
            for f in fields]
