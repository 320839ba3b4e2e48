"""Every public constructor of wbc: a missing, unknown or wrongly typed argument raises a WbcError
(ArgumentError) that names the argument and the class, before any work."""

from __future__ import annotations

import enum
import inspect
from typing import Protocol

import pytest

import wbc
from wbc import ArgumentError, WbcError

#: Public classes a user builds, whose arguments are checked (wbc.arguments).
CHECKED = [
    "CollisionAvoidance", "ComTask", "CommandHistory", "Configuration", "Controller",
    "DampingTask", "FrameTask", "KinematicLimits", "Level", "MotionLimit", "NormalTask",
    "OrientationTask", "PositionLimit", "PositionTask", "PostureTask", "RelativePoseTask",
    "TaskRows", "VelocityLimit", "Arm", "DualArm", "HeldObject", "ObjectShape", "JointLimit",
    "PublishedTable", "EnvelopeJoint", "VelocityEnvelope", "LimitTable",
]  # fmt: skip
#: Public classes left out, and why.
EXEMPT = {
    "Box": "a NamedTuple of two arrays, built by the limits every tick",
    "VelocityBounds": "a NamedTuple of two arrays, built by the kernels every tick",
    "LevelReport": "a result the solver builds",
    "LexicographicResult": "a result the solver builds",
    "TickResult": "a result the controller builds",
    "TickTimings": "a result the controller builds",
    "LexicographicSolver": "wbc/solver, rewritten under issue 37: every argument has a default",
    "StackedLevels": "wbc/solver, rewritten under issue 37: to decorate there",
    "Task": "an abstract base: its checks run in each task's super().__init__",
    "BoundingVolumes": "a NamedTuple of arrays, built by CollisionAvoidance",
    "CommandCheck": "a result wbc.check_commands builds",
    "Violation": "a result wbc.check_commands builds",
    "PairDistance": "a result CollisionAvoidance builds",
    "PairMinimum": "a result wbc.checks.min_pair_distances builds",
    "LevelLayout": "wbc/solver, rewritten under issue 37: to decorate there",
    "ProxQPBackend": "wbc/solver, rewritten under issue 37: every argument has a default",
    "QpsolversBackend": "wbc/solver, rewritten under issue 37: to decorate there",
    "QPOutcome": "a result a backend builds",
    "TableRow": "a NamedTuple a built-in limit builds for the limits' table",
    "TabulatedLimit": "an abstract base: each built-in limit's constructor is checked",
}


#: The packages whose public classes (their ``__all__``) are listed here, by their names.
PACKAGES = [wbc, wbc.checks, wbc.constraints, wbc.limits, wbc.models, wbc.solver, wbc.tasks]


def _class(name: str) -> type:
    return next(getattr(package, name) for package in PACKAGES if hasattr(package, name))


def _public_classes() -> list[str]:
    names = set()
    for package, name in [(p, n) for p in PACKAGES for n in p.__all__]:
        value = getattr(package, name)
        if not inspect.isclass(value) or issubclass(value, (BaseException, enum.Enum)):
            continue
        if Protocol in getattr(value, "__mro__", ()) or getattr(value, "_is_protocol", False):
            continue  # an extension point a user implements, never builds
        names.add(name)
    return sorted(names)


def test_every_public_class_is_checked_or_exempt_with_a_reason():
    assert _public_classes() == sorted(CHECKED + list(EXEMPT))


def _required(cls: type) -> list[str]:
    parameters = list(inspect.signature(cls.__init__).parameters.values())[1:]
    return [p.name for p in parameters if p.default is inspect.Parameter.empty]


@pytest.mark.parametrize("name", CHECKED)
def test_a_missing_argument_is_named(name):
    cls = _class(name)
    with pytest.raises(ArgumentError) as error:
        cls()
    assert isinstance(error.value, WbcError) and isinstance(error.value, TypeError)
    assert str(error.value).startswith(f"{name}: missing a required argument: ")
    assert f"'{_required(cls)[0]}'" in str(error.value) and f"{name}(" in str(error.value)


@pytest.mark.parametrize("name", CHECKED)
def test_an_unknown_argument_is_named(name):
    cls = _class(name)
    arguments = {parameter: None for parameter in _required(cls)}
    with pytest.raises(ArgumentError, match=f"^{name}: .*'no_such_argument'"):
        cls(**arguments, no_such_argument=1)


#: Classes whose first argument is a model, a configuration or a task: given a string instead.
TYPED_FIRST = {
    "CollisionAvoidance": "model must be a pinocchio.Model",
    "ComTask": "config must be a wbc.Configuration",
    "Configuration": "model must be a pinocchio.Model",
    "Controller": "config must be a wbc.Configuration",
    "DampingTask": "config must be a wbc.Configuration",
    "FrameTask": "config must be a wbc.Configuration",
    "MotionLimit": "model must be a pinocchio.Model",
    "NormalTask": "config must be a wbc.Configuration",
    "OrientationTask": "config must be a wbc.Configuration",
    "PositionLimit": "model must be a pinocchio.Model",
    "PositionTask": "config must be a wbc.Configuration",
    "PostureTask": "config must be a wbc.Configuration",
    "RelativePoseTask": "config must be a wbc.Configuration",
    "TaskRows": "task must be a wbc.Task",
    "VelocityLimit": "model must be a pinocchio.Model",
    "Arm": "model must be a pinocchio.Model",
    "DualArm": "model must be a pinocchio.Model",
}


@pytest.mark.parametrize(("name", "message"), TYPED_FIRST.items())
def test_a_wrongly_typed_model_config_or_task_is_named(name, message):
    cls = _class(name)
    arguments = {parameter: "not it" for parameter in _required(cls)}
    with pytest.raises(ArgumentError, match=f"^{name}: {message}, got str$"):
        cls(**arguments)


def test_position_limit_without_a_model_is_the_issue_s_case():
    with pytest.raises(WbcError, match=r"^PositionLimit: missing a required argument: 'model'"):
        wbc.PositionLimit()  # type: ignore[call-arg]


class Custom(wbc.Task):
    """A user's task: the base's checks run through super().__init__."""

    def __init__(self, model) -> None:
        super().__init__(gain=1.0, name="custom", model=model)

    def compute_error(self, config):
        raise NotImplementedError

    def compute_jacobian(self, config):
        raise NotImplementedError


def test_a_user_task_gets_the_base_s_checks():
    with pytest.raises(ArgumentError, match=r"^Custom: .*'no_such'"):
        Custom.__bases__[0].__init__(Custom.__new__(Custom), 1.0, "x", no_such=1)
