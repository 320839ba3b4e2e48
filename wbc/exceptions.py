"""The one exception hierarchy of :mod:`wbc`, rooted at :class:`WbcError`.

Every error the library raises on purpose derives from :class:`WbcError`, so a caller can catch the
whole family at once, or one specific child. Argument errors also derive from :class:`ValueError`
(or :class:`KeyError` for unknown names) so that generic code keeps working.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def plural(noun: str) -> str:
    """The English plural of a regular noun (``frame`` -> ``frames``, ``geometry`` ->
    ``geometries``, ``box`` -> ``boxes``)."""
    if len(noun) > 1 and noun.endswith("y") and noun[-2] not in "aeiou":
        return noun[:-1] + "ies"
    if noun.endswith(("s", "x", "z", "ch", "sh")):
        return noun + "es"
    return noun + "s"


class WbcError(Exception):
    """Root of every error raised by :mod:`wbc`."""


class InvalidArgumentError(WbcError, ValueError):
    """An argument has the wrong shape, is not finite, or is out of its valid range."""


class ArgumentError(InvalidArgumentError, TypeError):
    """A constructor's argument is missing, unknown, or of the wrong type (the message names it,
    and gives the signature). Also a ``TypeError``, what Python raises for the same mistakes."""


class UnknownNameError(WbcError, KeyError):
    """A name (frame, joint, solver, ordering...) is not one of the valid names.

    The message lists the valid names, or, when there are more than :attr:`MAX_LISTED` of them
    (a model's frames), the closest few (``difflib``, and names containing the one given)
    and their count; :attr:`valid` always holds them all, sorted.
    """

    #: Longer lists of valid names (a model's frames) are summarised by their closest matches.
    MAX_LISTED = 12
    #: How many close matches a summarised message gives at most.
    MATCHES = 5

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        super().__init__(self._message())

    def closest(self) -> list[str]:
        """Up to :attr:`MATCHES` valid names closest to :attr:`name`, best first."""
        text = str(self.name)
        matches = difflib.get_close_matches(text, self.valid, n=self.MATCHES, cutoff=0.5)
        folded = text.casefold()
        if folded:
            matches += [v for v in self.valid if folded in v.casefold() and v not in matches]
        return matches[: self.MATCHES]

    def _message(self) -> str:
        head = f"unknown {self.kind} {self.name!r}"
        kinds = plural(self.kind)
        if len(self.valid) <= self.MAX_LISTED:
            return f"{head}; valid {kinds} are: {', '.join(self.valid)}"
        matches = self.closest()
        found = f"the closest are: {', '.join(matches)}" if matches else "none is close"
        return (
            f"{head}; of the {len(self.valid)} valid {kinds}, {found} (the error's "
            f"`valid` attribute lists them all)"
        )

    def __str__(self) -> str:  # KeyError would otherwise print the repr of the message
        return str(self.args[0])


class TaskShapeError(InvalidArgumentError):
    """A task's error, Jacobian, feed-forward or desired velocity has the wrong shape.

    The message names the task, the method, the expected and the actual shape.
    """


class IgnoredOverrideError(InvalidArgumentError):
    """A subclass of a built-in task overrides a helper that its rows never call (they come
    from one compiled call): the override would be ignored, so the task is refused when built.

    The message names the class, the methods and what to override instead.
    """


class NonFiniteTaskError(InvalidArgumentError):
    """A task's desired velocity or Jacobian turned NaN or infinite during a run.

    Raised by :meth:`~wbc.Controller.compute_velocity` before any solve; the message names the
    task, its level and the quantity. No command is returned that tick: the caller's loop
    decides what the robot does (e.g. hold, or zero velocity).
    """


class ModelMismatchError(InvalidArgumentError):
    """A task was built for another robot model than the controller's (its frame indices would
    point at other frames)."""


class SolverError(WbcError):
    """A level was not solved and the controller was asked to fail rather than fall back
    (``Controller(..., strict=True)``); the message gives the solver's status."""


class ViewerError(WbcError):
    """The meshcat viewer could not be started, or stopped answering."""


class OutputPathError(InvalidArgumentError):
    """An output path cannot be written: it names a folder, a device, a FIFO or a socket (which a
    write would replace), or its folder cannot be created or written. The message says which."""
