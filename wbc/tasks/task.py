"""The task interface: an error to drive to zero, its Jacobian, and the target's own velocity.

A task of dimension ``m`` gives, at a configuration:

- ``compute_error(config)``: target minus current, shape ``(m,)`` (task units);
- ``compute_jacobian(config)``: shape ``(m, nv)``, ``d(current)/dt = J q_dot``;
- ``compute_feedforward(config)``: the target's own velocity, shape ``(m,)`` (zero by default).

The *desired task velocity* is ``gain * error + feedforward`` (:meth:`Task.compute_desired_velocity`)
and a solver looks for ``q_dot`` with ``J q_dot ~= desired``: with a perfect solution the error
decays as ``exp(-gain t)``. Sign convention: near the target, ``d(error)/dt = feedforward - J q_dot``.

Inside a level, each row's residual ``J_i q_dot - desired_i`` is multiplied by the task's
:attr:`Task.weight` (1 by default, per task or per row; what pink and mink call ``cost``), so the
level minimises ``sum_i (w_i (J_i q_dot - desired_i))^2``.

Which code computes the rows (the rule):

- A task written in Python (a *prepared* task of the controller's slot table,
  :mod:`wbc.tasks.slots`): the controller calls one method per task and tick,
  :meth:`Task.compute_rows`, the Jacobian and the desired velocity together; it calls
  ``compute_jacobian`` and ``compute_desired_velocity``, so such a task needs nothing more.
- A built-in class (exactly that class) has an op of the slot table: the controller's compiled
  tick computes its rows from its parameter block (:class:`BuiltInTask`) with the same compiled
  function its ``compute_*`` methods call (a :class:`CompiledTask`'s ``terms``).
- A subclass of a built-in task (``class MyTask(PositionTask)``) is prepared: its rows are
  ``Task.compute_rows``, so whatever ``compute_*`` method it overrides is honoured (at the
  Python methods' cost).
- A subclass that overrides only a helper of the built-in class (``compute_position``,
  ``compute_normal``, ...), which no row method it inherits calls, is refused when built with
  :class:`~wbc.exceptions.IgnoredOverrideError`, in the line that says so: its override would be
  ignored.
- A method assigned on an instance is not a subclass: a controller refuses a task whose
  ``compute_rows`` disagrees with its ``compute_jacobian`` and ``compute_desired_velocity`` at
  construction (subclass instead).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike, NDArray

from ..arguments import checked_arguments
from ..configuration import Configuration
from ..exceptions import IgnoredOverrideError, InvalidArgumentError
from ..validation import as_nonnegative

#: What :attr:`Task.row_weight` holds: None (every weight 1), one weight, or one per row.
RowWeight = float | NDArray[np.float64] | None


def as_weight(value: ArrayLike, dimension: int | None, name: str) -> float | NDArray[np.float64]:
    """``value`` as a weight: a finite number >= 0, or finite numbers >= 0 of shape
    ``(dimension,)`` (any length while the dimension is not known); a clear error otherwise."""
    if np.ndim(value) == 0:
        return as_nonnegative(value, name)  # type: ignore[arg-type]
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise InvalidArgumentError(
            f"{name} must be a number or a vector of numbers, got {value!r}"
        ) from error
    if array.ndim != 1 or (dimension is not None and array.shape[0] != dimension):
        expected = "(m,)" if dimension is None else f"({dimension},)"
        raise InvalidArgumentError(
            f"{name} must be a number or a vector of shape {expected} (one weight per row), got "
            f"shape {array.shape}"
        )
    if not (np.isfinite(array).all() and (array >= 0.0).all()):
        raise InvalidArgumentError(f"{name} must be finite and >= 0, got {array}")
    array.setflags(write=False)
    return array


class Task(ABC):
    """Base class of every task. Subclasses set ``dimension`` and implement two methods.

    Parameters
    ----------
    gain:
        Error feedback gain (1/s), >= 0.
    name:
        Label used in diagnostics.
    model:
        The Pinocchio model the task was built for (its frame indices refer to it), or None for
        a task that works with any model; a controller refuses a task built for another model.
    weight:
        The rows' weight inside their level (see :attr:`weight`), 1 by default.
    """

    dimension: int

    @checked_arguments
    def __init__(
        self, gain: float, name: str, model: pin.Model | None = None, weight: ArrayLike = 1.0
    ) -> None:
        self.gain = as_nonnegative(gain, "gain")
        self.name = str(name)
        self.model = model
        self.weight = weight

    @property
    def weight(self) -> float | NDArray[np.float64]:
        """The rows' weight inside their level: a number >= 0 for every row, or one per row,
        shape ``(dimension,)``. Each row of the level's least-squares objective is multiplied
        by it (pink's and mink's ``cost``): ``sum_i (w_i (J_i q_dot - desired_i))^2``. A weight
        only trades the rows of one level against each other; priorities stay strict."""
        return self._weight

    @weight.setter
    def weight(self, value: ArrayLike) -> None:
        weight = as_weight(value, getattr(self, "dimension", None), f"task {self.name!r}: weight")
        self._weight = weight
        unit = weight == 1.0 if isinstance(weight, float) else bool((weight == 1.0).all())
        self.row_weight: RowWeight = None if unit else weight

    @abstractmethod
    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """Target minus current, shape ``(dimension,)``."""

    @abstractmethod
    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """Task Jacobian, shape ``(dimension, nv)``."""

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """Velocity of the target itself, shape ``(dimension,)``; zero unless set."""
        return np.zeros(self.dimension)

    def compute_desired_velocity(self, config: Configuration) -> NDArray[np.float64]:
        """Desired task velocity ``gain * error + feedforward``, shape ``(dimension,)``."""
        return self.gain * self.compute_error(config) + self.compute_feedforward(config)

    def compute_rows(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Jacobian ``(dimension, nv)`` and desired velocity ``(dimension,)`` at ``config``: what
        the controller calls, once per task and tick. Here ``compute_jacobian`` and
        ``compute_desired_velocity``; a built-in task's one compiled call (see the module)."""
        return self.compute_jacobian(config), self.compute_desired_velocity(config)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r}, gain={self.gain})"


class BuiltInTask(Task):
    """Base of the library's tasks: their numbers in one parameter block, written in place.

    :attr:`parameters` (float64) holds the gain, one weight per row, then the task's own
    fields (its target, feed-forward, constants) one after the other; :attr:`gain`,
    :attr:`~Task.weight` and each task's ``set_target`` and properties write into it, never
    rebinding a new array, so compiled code reads a task's current numbers from the block. A
    subclass calls :meth:`allocate_block` before ``super().__init__``.
    """

    #: Offsets of the block's first fields (the task's own fields follow: :meth:`field`).
    GAIN, WEIGHTS = 0, 1

    def allocate_block(self, dimension: int, **sizes: int) -> None:
        """The block: the gain, ``dimension`` weights, then ``sizes`` (field name: length)."""
        self.parameters: NDArray[np.float64] = np.zeros(1 + dimension + sum(sizes.values()))
        self._fields: dict[str, NDArray[np.float64]] = {}
        offset = 1 + dimension
        for name, size in sizes.items():
            self._fields[name] = self.parameters[offset : offset + size]
            offset += size

    def field(self, name: str) -> NDArray[np.float64]:
        """The block's field ``name``: a writable view of :attr:`parameters`."""
        return self._fields[name]

    def __getstate__(self) -> dict[str, Any]:
        """Pickled with every view of :attr:`parameters` (the fields, the task's reshaped
        views of them) as its place in the block: plain pickling (and ``copy.deepcopy``) would
        load a view as a copy, which ``set_target`` would then write while the compiled tick
        reads the block (rebuilt on load)."""
        block = self.parameters
        state = self.__dict__.copy()
        places = {}
        for name, value in self.__dict__.items():
            if isinstance(value, np.ndarray) and value.base is block and value.flags.c_contiguous:
                places[name] = _place(value, block)
                del state[name]
        state["_fields"] = {name: _place(view, block) for name, view in self._fields.items()}
        state["_block_views"] = places
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        places = state.pop("_block_views", {})
        self.__dict__.update(state)
        block = self.parameters
        for name, (first, shape) in places.items():
            self.__dict__[name] = block[first : first + math.prod(shape)].reshape(shape)
        self._fields = {
            name: block[first : first + math.prod(shape)].reshape(shape)
            for name, (first, shape) in self._fields.items()
        }

    @property
    def gain(self) -> float:
        """Error feedback gain (1/s), >= 0 (the block's first entry)."""
        return float(self.parameters[self.GAIN])

    @gain.setter
    def gain(self, value: float) -> None:
        self.parameters[self.GAIN] = as_nonnegative(value, "gain")

    @Task.weight.setter  # type: ignore[attr-defined]
    def weight(self, value: ArrayLike) -> None:
        Task.weight.fset(self, value)  # type: ignore[attr-defined]
        self.parameters[self.WEIGHTS : self.WEIGHTS + self.dimension] = self._weight


def _place(view: NDArray[np.float64], block: NDArray[np.float64]) -> tuple[int, tuple[int, ...]]:
    """Where the C-contiguous ``view`` of ``block`` starts (an index) and its shape."""
    return (view.ctypes.data - block.ctypes.data) // block.itemsize, view.shape


#: What the rows of a subclass of a built-in task come from (``Task.compute_rows`` and the
#: methods it calls, or ``terms``): a subclass that overrides one of them is honoured.
ROW_METHODS = frozenset(
    {
        "terms", "compute_rows", "compute_error", "compute_jacobian", "compute_feedforward",
        "compute_desired_velocity",
    }
)  # fmt: skip


class CompiledTask(BuiltInTask):
    """Base of the built-in tasks whose rows come from one compiled call, :meth:`terms`.

    ``terms(config)`` returns the Jacobian ``(dimension, nv)`` and an array ``(3, dimension)``:
    the error, the feed-forward and the desired velocity ``gain * error + feedforward``. The
    ``compute_*`` methods read it; :meth:`compute_rows` returns its Jacobian and desired
    velocity when the task's class is the one that defines ``terms`` (a built-in class), and
    is ``Task.compute_rows`` for a subclass of it (see the module's rule).
    """

    #: The helper methods a subclass overrides that no row method of the subclass can call
    #: (set per class by ``__init_subclass__``; a subclass with any is refused when built).
    _ignored_overrides: tuple[str, ...] = ()

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        built_in = next((base for base in cls.__mro__ if "terms" in base.__dict__), None)
        if built_in is None or built_in is cls:
            cls._ignored_overrides = ()
            return
        below = cls.__mro__[: cls.__mro__.index(built_in)]
        overridden = {name for klass in below for name in klass.__dict__}
        cls._ignored_overrides = (
            ()
            if overridden & ROW_METHODS
            else tuple(
                sorted(
                    name
                    for name in overridden
                    if name.startswith("compute_") and callable(getattr(built_in, name, None))
                )
            )
        )

    def __init__(
        self, gain: float, name: str, model: pin.Model | None = None, weight: ArrayLike = 1.0
    ) -> None:
        if self._ignored_overrides:
            built_in = next(base for base in type(self).__mro__ if "terms" in base.__dict__)
            methods = ", ".join(self._ignored_overrides)
            raise IgnoredOverrideError(
                f"{type(self).__name__} overrides {methods} of {built_in.__name__}, which its "
                f"rows never call (they come from one compiled call, terms): override "
                f"compute_error or compute_jacobian too (they are honoured), or subclass Task"
            )
        super().__init__(gain, name, model, weight)

    @abstractmethod
    def terms(self, config: Configuration) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The Jacobian ``(dimension, nv)`` and the error, feed-forward and desired velocity
        ``(3, dimension)`` at ``config``, from one compiled call."""

    def compute_error(self, config: Configuration) -> NDArray[np.float64]:
        """Target minus current, shape ``(dimension,)`` (row 0 of :meth:`terms`)."""
        return self.terms(config)[1][0]

    def compute_jacobian(self, config: Configuration) -> NDArray[np.float64]:
        """Task Jacobian, shape ``(dimension, nv)`` (shared until the next update: do not
        modify)."""
        return self.terms(config)[0]

    def compute_feedforward(self, config: Configuration) -> NDArray[np.float64]:
        """Velocity of the target itself, shape ``(dimension,)`` (row 1 of :meth:`terms`)."""
        return self.terms(config)[1][1]

    def compute_rows(
        self, config: Configuration
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The Jacobian and the desired velocity of :meth:`terms` for a built-in class;
        ``Task.compute_rows`` (the Python methods) for a subclass of one."""
        if "terms" not in type(self).__dict__:
            return super().compute_rows(config)
        jacobian, terms = self.terms(config)
        return jacobian, terms[2]
