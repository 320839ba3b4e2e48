"""The one exception hierarchy of :mod:`wbc`, rooted at :class:`WbcError`.

Every error the library raises on purpose derives from :class:`WbcError`, so a caller can catch the
whole family at once, or one specific child. Argument errors also derive from :class:`ValueError`
(or :class:`KeyError` for unknown names) so that generic code keeps working.
"""

from __future__ import annotations

from collections.abc import Iterable


class WbcError(Exception):
    """Root of every error raised by :mod:`wbc`."""


class InvalidArgumentError(WbcError, ValueError):
    """An argument has the wrong shape, is not finite, or is out of its valid range."""


class UnknownNameError(WbcError, KeyError):
    """A name (frame, joint, solver, ordering...) is not one of the valid names.

    The message lists the valid names.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = sorted(valid)
        super().__init__(f"unknown {kind} {name!r}; valid {kind}s are: {', '.join(self.valid)}")

    def __str__(self) -> str:  # KeyError would otherwise print the repr of the message
        return str(self.args[0])


class TaskShapeError(InvalidArgumentError):
    """A task's error, Jacobian, feed-forward or desired velocity has the wrong shape.

    The message names the task, the method, the expected and the actual shape.
    """


class ModelMismatchError(InvalidArgumentError):
    """A task was built for another robot model than the controller's (its frame indices would
    point at other frames)."""


class SolverError(WbcError):
    """A level was not solved and the controller was asked to fail rather than fall back
    (``Controller(..., strict=True)``); the message gives the solver's status."""


class ViewerError(WbcError):
    """The meshcat viewer could not be started, or stopped answering."""
