"""`DataRows`: the same elements of one array of each of n MjData, read or written at once.

One call of the compiled `_data_rows` instead of numpy indexing per sub-env.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from loco_suite.simulation import _data_rows


class DataRows:
    """Elements `indices` ((k,) or (n, k)) of n float64 arrays (e.g. each `data.qpos`).
    The arrays must stay alive and in place; the instance keeps them referenced."""

    def __init__(self, arrays: Sequence[np.ndarray], indices: np.ndarray) -> None:
        arrays = [np.asarray(array) for array in arrays]
        for array in arrays:
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError(f"DataRows reads C-contiguous float64 arrays, got "
                                 f"{array.dtype} with strides {array.strides}")
        n = len(arrays)
        indices = np.array(indices, dtype=np.intp)
        if indices.ndim not in (1, 2) or (indices.ndim == 2 and indices.shape[0] != n):
            raise ValueError(f"indices must be (k,) or ({n}, k), got {indices.shape}")
        rows = np.broadcast_to(indices, (n, indices.shape[-1]))
        for array, row in zip(arrays, rows, strict=True):
            if row.size and (row.min() < 0 or row.max() >= array.size):
                raise IndexError(f"indices {row.min()}..{row.max()} outside an array of "
                                 f"size {array.size}")
        self._arrays = arrays  # referenced: the addresses stay valid
        self._indices = np.ascontiguousarray(indices)
        self._indices.flags.writeable = False
        self._addresses = np.array([array.ctypes.data for array in arrays], np.uint64)
        self.shape = (n, indices.shape[-1])

    def read(self, out: np.ndarray | None = None) -> np.ndarray:
        """The elements, (n, k) float64 (into `out` when given, C-contiguous)."""
        if out is None:
            out = np.empty(self.shape)
        elif out.shape != self.shape or out.dtype != np.float64 or not out.flags.c_contiguous:
            raise ValueError(f"out must be C-contiguous float64 {self.shape}, got "
                             f"{out.dtype} {out.shape}")
        _data_rows.gather(self._addresses, self._indices, out)
        return out

    def write(self, values: np.ndarray) -> None:
        """Sets the elements to `values` (n, k)."""
        values = np.ascontiguousarray(values, dtype=np.float64)
        if values.shape != self.shape:
            raise ValueError(f"values must be {self.shape}, got {values.shape}")
        _data_rows.scatter(self._addresses, self._indices, values)
