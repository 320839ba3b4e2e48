"""Argument checks for the library and its users (each raises :class:`InvalidArgumentError`, or
the subclass given as ``error``), and the compiled finiteness tests they use."""

from __future__ import annotations

import math
import numbers

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from .exceptions import InvalidArgumentError


@njit(cache=True)
def all_finite(matrix: NDArray[np.float64], vector: NDArray[np.float64]) -> bool:
    """Whether every entry of ``matrix`` (any 2-D shape) and ``vector`` (1-D) is finite."""
    for value in matrix.flat:
        if not np.isfinite(value):
            return False
    for value in vector:  # noqa: SIM110 (an explicit loop compiles; all(generator) does not)
        if not np.isfinite(value):
            return False
    return True


@njit(cache=True)
def upper_rows_valid(C: NDArray[np.float64], d: NDArray[np.float64]) -> bool:
    """Whether rows ``C x <= d`` are usable: ``C`` finite, ``d`` finite or ``+inf``."""
    for value in C.flat:
        if not np.isfinite(value):
            return False
    for value in d:  # noqa: SIM110 (an explicit loop compiles)
        if not (np.isfinite(value) or value == np.inf):
            return False
    return True


@njit(cache=True)
def finite_vector(vector: NDArray[np.float64]) -> bool:
    """Whether every entry of the 1-D ``vector`` is finite (``np.isfinite(v).all()``, faster)."""
    for value in vector:  # noqa: SIM110 (an explicit loop compiles; all(generator) does not)
        if not np.isfinite(value):
            return False
    return True


def as_vector(value: ArrayLike, size: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a float vector of ``size`` entries (any size when None); its values
    are not checked."""
    array = np.asarray(value, dtype=float)
    if array.ndim != 1 or (size is not None and array.shape[0] != size):
        expected = f"({size},)" if size is not None else "a 1-D vector"
        raise InvalidArgumentError(f"{name} must have shape {expected}, got {array.shape}")
    return array


def as_finite_vector(value: ArrayLike, size: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a finite float vector of ``size`` entries (any size when None)."""
    array = as_vector(value, size, name)
    if not finite_vector(array):
        raise InvalidArgumentError(f"{name} must be finite, got {array}")
    return array


def as_matrix(value: ArrayLike, cols: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a 2-D float matrix with ``cols`` columns (any when None); its values
    are not checked."""
    array = np.asarray(value, dtype=float)
    if array.ndim != 2 or (cols is not None and array.shape[1] != cols):
        expected = f"(m, {cols})" if cols is not None else "a 2-D matrix"
        raise InvalidArgumentError(f"{name} must have shape {expected}, got {array.shape}")
    return array


def as_finite_matrix(value: ArrayLike, cols: int | None, name: str) -> NDArray[np.float64]:
    """Return ``value`` as a finite 2-D float matrix with ``cols`` columns (any when None)."""
    array = as_matrix(value, cols, name)
    if not np.isfinite(array).all():
        raise InvalidArgumentError(f"{name} must be finite")
    return array


def as_nonnegative(
    value: float, name: str, error: type[InvalidArgumentError] = InvalidArgumentError
) -> float:
    """Return ``value`` as a finite float >= 0 (a real number: not a string or a bool)."""
    if isinstance(value, (str, bytes, bool)) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a real number >= 0, got {type(value).__name__} {value!r}")
    number = float(value)
    if not math.isfinite(number) or number < 0.0:
        raise error(f"{name} must be a finite number >= 0, got {value!r}")
    return number


def as_positive(
    value: float, name: str, error: type[InvalidArgumentError] = InvalidArgumentError
) -> float:
    """Return ``value`` as a finite float > 0 (a real number: not a string or a bool)."""
    if isinstance(value, (str, bytes, bool)) or not isinstance(value, numbers.Real):
        raise error(f"{name} must be a real number > 0, got {type(value).__name__} {value!r}")
    number = float(value)
    if not math.isfinite(number) or number <= 0.0:
        raise error(f"{name} must be a finite number > 0, got {value!r}")
    return number
