"""`DataRows` reads and writes the same elements of many MjData arrays as numpy indexing
does, compiled or not, and refuses what it cannot read safely."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from loco_suite.simulation import data_rows
from loco_suite.simulation.data_rows import DataRows

_XML = """
<mujoco>
  <worldbody>
    <body><freejoint/><geom size="0.1"/></body>
    <body pos="1 0 0"><joint name="hinge" type="hinge"/><geom size="0.1"/></body>
  </worldbody>
  <actuator><motor joint="hinge"/></actuator>
</mujoco>
"""


def _datas(n: int) -> tuple[mujoco.MjModel, list[mujoco.MjData]]:
    model = mujoco.MjModel.from_xml_string(_XML)
    datas = [mujoco.MjData(model) for _ in range(n)]
    rng = np.random.default_rng(0)
    for data in datas:
        data.qpos[:] = rng.normal(size=model.nq)
        mujoco.mj_forward(model, data)
    return model, datas


def test_read_shared_and_per_row_indices_as_numpy():
    _, datas = _datas(3)
    shared = np.array([7, 0, 3, 3])
    rows = DataRows([data.qpos for data in datas], shared)
    np.testing.assert_array_equal(rows.read(), [data.qpos[shared] for data in datas])
    per_row = np.array([[0, 1], [2, 5], [4, 3]])
    xpos = DataRows([data.geom_xpos for data in datas], per_row)  # flat indices of (ngeom, 3)
    out = np.full((3, 2), np.nan)
    assert xpos.read(out) is out
    expected = [data.geom_xpos.ravel()[row] for data, row in zip(datas, per_row, strict=True)]
    np.testing.assert_array_equal(out, expected)


def test_write_sets_only_the_indexed_elements():
    _, datas = _datas(2)
    before = [data.qvel.copy() for data in datas]
    DataRows([data.qvel for data in datas], [6, 0]).write(np.array([[1.5, -2.0], [3.0, 4.0]]))
    for data, old, (a, b) in zip(datas, before, [(1.5, -2.0), (3.0, 4.0)], strict=True):
        expected = old.copy()
        expected[6], expected[0] = a, b
        np.testing.assert_array_equal(data.qvel, expected)


def test_written_controls_drive_the_physics():
    model, datas = _datas(2)
    DataRows([data.ctrl for data in datas], [0]).write(np.array([[0.0], [1.0]]))
    for data in datas:
        mujoco.mj_step(model, data, 10)
    assert datas[0].qvel[6] != datas[1].qvel[6]
    assert datas[1].ctrl[0] == 1.0


def test_bad_input_is_refused_with_the_reason():
    _, datas = _datas(2)
    with pytest.raises(IndexError, match="outside an array of size 8"):
        DataRows([data.qpos for data in datas], [8])
    with pytest.raises(IndexError):
        DataRows([data.qpos for data in datas], [-1])
    with pytest.raises(ValueError, match="float64"):
        DataRows([data.qpos.astype(np.float32) for data in datas], [0])
    with pytest.raises(ValueError, match="C-contiguous"):
        DataRows([data.geom_xpos[:, 0] for data in datas], [0])
    with pytest.raises(ValueError, match=r"\(2, k\)"):
        DataRows([data.qpos for data in datas], np.zeros((3, 1), int))
    rows = DataRows([data.qpos for data in datas], [0, 1])
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        rows.read(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"\(2, 2\)"):
        rows.write(np.zeros(4))


def test_compiled_calls_check_their_shapes():
    addresses = np.zeros(2, np.uint64)
    with pytest.raises(ValueError, match="n x k values"):
        data_rows._data_rows.gather(addresses, np.zeros(1, np.intp), np.zeros(3))
    with pytest.raises(ValueError, match="indices: expected 1 or 2 entries, got 3"):
        data_rows._data_rows.gather(addresses, np.zeros(3, np.intp), np.zeros(2))
    with pytest.raises(TypeError):
        data_rows._data_rows.gather(addresses, np.zeros(1, np.intp), np.zeros(2).tobytes())
