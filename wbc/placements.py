"""Pinocchio's placement vectors (``data.oMf``, ``geometry_data.oMg``) as NumPy rows, without a
copy per tick.

A placement row holds 12 numbers: the rotation ``R`` column-major (``R[i, j]`` at ``3 j + i``),
then the translation (m). Reading a ``pinocchio.SE3`` through its Python binding builds a
wrapper and an array for each access (a few microseconds each); a view of the vector's own
storage follows every kinematics update at no cost.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

#: Bytes of one ``pinocchio.SE3`` in a ``std::vector``: a column-major 3x3 rotation, then the
#: translation (12 doubles).
SE3_BYTES = 96


def placement_view(placements: Any, writeable: bool = False) -> NDArray[np.float64] | None:
    """The ``std::vector<SE3>`` ``placements`` (e.g. ``data.oMf``) as an (n, 12) view of its
    own storage, in the row layout of this module, read-only unless ``writeable`` (then
    compiled code may write the placements in place). It follows every update of the
    vector's elements; keep the object that owns the vector alive as long as the view, and do
    not resize the vector.

    None when the storage is not the expected contiguous vector (checked element by element)
    or is empty: then use :func:`placement_copy` after each update.
    """
    count = len(placements)
    if count == 0:
        return None
    rotation = placements[0].rotation
    start = rotation.ctypes.data
    contiguous = rotation.strides == (8, 24) and all(
        placements[i].rotation.ctypes.data == start + i * SE3_BYTES
        and placements[i].translation.ctypes.data == start + i * SE3_BYTES + 72
        for i in range(count)
    )
    if not contiguous:
        return None
    view: NDArray[np.float64] = np.lib.stride_tricks.as_strided(
        rotation, shape=(count, 12), strides=(SE3_BYTES, 8), writeable=writeable
    )
    return view


def placement_copy(placements: Any) -> NDArray[np.float64]:
    """The current ``placements`` as an (n, 12) array in the row layout of this module."""
    rows = [np.concatenate([m.rotation.ravel("F"), m.translation]) for m in placements]
    return np.array(rows, dtype=np.float64).reshape(-1, 12)


def rotation_of(row: NDArray[np.float64]) -> NDArray[np.float64]:
    """The rotation (3, 3) of a placement row (12,), as a view."""
    return row[:9].reshape(3, 3).T
