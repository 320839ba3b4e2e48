"""Constructor arguments checked at the door: a missing, unknown or wrongly typed argument raises
:class:`~wbc.exceptions.ArgumentError` naming it, before any work (Python's own ``TypeError``
would not name the class, and a wrong model would fail deep inside Pinocchio).

:func:`checked_arguments` decorates an ``__init__``: it binds the call to the signature, then checks
each argument annotated with one of :data:`CHECKED_TYPES` (a Pinocchio model or geometry model, a
:class:`~wbc.configuration.Configuration`, a :class:`~wbc.tasks.task.Task`) with ``isinstance``.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Callable
from typing import Any, TypeVar

from .exceptions import ArgumentError

#: Annotations (as written, ``from __future__ import annotations``) checked with ``isinstance``:
#: the module and the name of the class each stands for, and its public name (for messages).
CHECKED_TYPES = {
    "pin.Model": ("pinocchio", "Model", "pinocchio.Model"),
    "pin.GeometryModel": ("pinocchio", "GeometryModel", "pinocchio.GeometryModel"),
    "Configuration": ("wbc.configuration", "Configuration", "wbc.Configuration"),
    "Task": ("wbc.tasks.task", "Task", "wbc.Task"),
    "pin.SE3": ("pinocchio", "SE3", "pinocchio.SE3"),
}

Init = TypeVar("Init", bound=Callable[..., None])
Class = TypeVar("Class", bound=type)


def checked_dataclass(cls: Class) -> Class:
    """A dataclass whose generated ``__init__`` is :func:`checked_arguments`'s (put above
    ``@dataclass``)."""
    cls.__init__ = checked_arguments(cls.__init__)  # type: ignore[misc]
    return cls


def _shown(default: Any) -> str:
    """A default as the signature shows it (``...`` for a dataclass's default factory)."""
    shown = repr(default)
    return "..." if shown == "<factory>" else shown


def checked_arguments(init: Init) -> Init:
    """``init`` (an ``__init__``) raising :class:`ArgumentError` for a missing, unknown or wrongly
    typed argument, naming the argument and the class's signature."""
    signature = inspect.signature(init)
    checked = [
        (name, CHECKED_TYPES[str(parameter.annotation)])
        for name, parameter in signature.parameters.items()
        if str(parameter.annotation) in CHECKED_TYPES
    ]

    listed = ", ".join(
        name
        if parameter.default is inspect.Parameter.empty
        else f"{name}={_shown(parameter.default)}"
        for name, parameter in list(signature.parameters.items())[1:]
    )

    @functools.wraps(init)
    def wrapper(self: Any, *args: Any, **kwargs: Any) -> None:
        owner = type(self).__name__
        try:
            bound = signature.bind(self, *args, **kwargs)
        except TypeError as error:
            raise ArgumentError(f"{owner}: {error}; the arguments are {owner}({listed})") from None
        for name, (module, kind, public) in checked:
            if name in bound.arguments:
                value, expected = (
                    bound.arguments[name],
                    getattr(importlib.import_module(module), kind),
                )
                if not isinstance(value, expected):
                    raise ArgumentError(
                        f"{owner}: {name} must be a {public}, got {type(value).__name__}"
                    )
        init(self, *args, **kwargs)

    return wrapper  # type: ignore[return-value]
