"""Small argument checks shared by the library (each raises :class:`InvalidArgumentError`)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ._kernels import finite_vector
from .exceptions import InvalidArgumentError


def as_finite_vector(value: ArrayLike, size: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a finite float vector of ``size`` entries (any size when None)."""
    array = np.asarray(value, dtype=float)
    if array.ndim != 1 or (size is not None and array.shape[0] != size):
        expected = f"({size},)" if size is not None else "a 1-D vector"
        raise InvalidArgumentError(f"{name} must have shape {expected}, got {array.shape}")
    if not finite_vector(array):
        raise InvalidArgumentError(f"{name} must be finite, got {array}")
    return array


def as_finite_matrix(value: ArrayLike, cols: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a finite 2-D float matrix with ``cols`` columns (any when None)."""
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or (cols is not None and array.shape[1] != cols):
        expected = f"(m, {cols})" if cols is not None else "a 2-D matrix"
        raise InvalidArgumentError(f"{name} must have shape {expected}, got {array.shape}")
    if not np.isfinite(array).all():
        raise InvalidArgumentError(f"{name} must be finite")
    return array


def as_nonnegative(value: float, name: str) -> float:
    """Return ``value`` as a finite float >= 0."""
    number = float(value)
    if not math.isfinite(number) or number < 0.0:
        raise InvalidArgumentError(f"{name} must be a finite number >= 0, got {value!r}")
    return number


def as_positive(value: float, name: str) -> float:
    """Return ``value`` as a finite float > 0."""
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise InvalidArgumentError(f"{name} must be a finite number > 0, got {value!r}")
    return number
