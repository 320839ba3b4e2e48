"""What one ``compute_velocity`` calls: numba dispatches and Pinocchio calls, counted.

``python -m bench.dispatches`` prints, for the setter's dual-Panda stack (the report's default
settings: the Panda's motion limit, collision avoidance) and the README's single Panda with the
Panda motion limit, every compiled entry the tick enters from Python and every Pinocchio function
it calls, per tick, averaged over a short run.

How they are counted:

* A numba dispatcher called from Python reports a ``call`` event to :func:`sys.setprofile`
  whose code object is the compiled function's ``py_func.__code__`` (numba does so for
  profilers); compiled code calling compiled code reports nothing. So the count is the number
  of Python-to-compiled transitions, each of which unboxes its arguments and boxes its results.
* Pinocchio's functions are Boost.Python objects, which report nothing to a profiler; they are
  counted by replacing the ``pinocchio`` module's functions with counting wrappers while the
  call runs (the library calls them as ``pin.name(...)``, so it sees the wrappers).
"""

from __future__ import annotations

import sys
from collections import Counter
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import Any, NamedTuple, TypeVar

import numpy as np
import pinocchio as pin
from numba.core.registry import CPUDispatcher

Result = TypeVar("Result")


class CallCounts(NamedTuple):
    """Calls made while a function ran: numba dispatches and Pinocchio calls, by name."""

    dispatches: Counter[str]
    pinocchio: Counter[str]


def dispatchers(package: str = "wbc") -> dict[str, CPUDispatcher]:
    """Every numba dispatcher defined in the loaded modules of ``package``, by ``module.name``."""
    found: dict[str, CPUDispatcher] = {}
    for name, module in list(sys.modules.items()):
        if module is None or not (name == package or name.startswith(package + ".")):
            continue
        for value in list(vars(module).values()):
            if isinstance(value, CPUDispatcher) and value.py_func.__module__ == name:
                found[f"{name}.{value.py_func.__name__}"] = value
    return found


def compiled_entries(package: str = "wbc") -> dict[int, str]:
    """:func:`dispatchers` by the ``id`` of their Python function's code object (what a profiler
    sees; by identity: a code object's hash is not stable while numba traces it)."""
    return {id(value.py_func.__code__): name for name, value in dispatchers(package).items()}


@contextmanager
def _counting_pinocchio(counts: Counter[str]) -> Iterator[None]:
    """Replace the ``pinocchio`` module's Boost.Python functions by counting wrappers."""
    originals: dict[str, Any] = {}
    for name in dir(pin):
        value = getattr(pin, name)
        if type(value).__name__ == "function" and type(value).__module__ == "Boost.Python":
            originals[name] = value

    def wrapper(name: str, function: Any) -> Callable[..., Any]:
        def counted(*args: Any, **kwargs: Any) -> Any:
            counts[name] += 1
            return function(*args, **kwargs)

        return counted

    for name, function in originals.items():
        setattr(pin, name, wrapper(name, function))
    try:
        yield
    finally:
        for name, function in originals.items():
            setattr(pin, name, function)


def count_calls(call: Callable[[], Result], package: str = "wbc") -> tuple[Result, CallCounts]:
    """Run ``call()`` and count the numba dispatches into ``package``'s compiled functions and
    the Pinocchio calls it makes; returns its result and the counts."""
    entries = compiled_entries(package)
    dispatched: Counter[str] = Counter()
    pinocchio: Counter[str] = Counter()

    def profile(frame: FrameType, event: str, _: object) -> None:
        if event == "call":
            name = entries.get(id(frame.f_code))
            if name is not None:
                dispatched[name] += 1

    with _counting_pinocchio(pinocchio):
        previous = sys.getprofile()
        sys.setprofile(profile)
        try:
            result = call()
        finally:
            sys.setprofile(previous)
    return result, CallCounts(dispatched, pinocchio)


class Loop(NamedTuple):
    """A stack ready to tick: ``step()`` runs one ``compute_velocity`` and integrates it;
    ``tick()`` runs ``compute_velocity`` alone at the current configuration."""

    name: str
    step: Callable[[], None]
    tick: Callable[[], Any]


def setter_loop(dt: float = 0.001) -> Loop:
    """The setter's dual-Panda controller with the report's default settings (motion limit,
    collision avoidance), at home, its position target 5 cm up (ticks with a demand)."""
    from experiments.setter.act.setter import BallSetter, SetterSettings
    from robots import load_dual_panda

    setter = BallSetter(load_dual_panda(), SetterSettings(), gravity=9.81)
    config = setter.config
    setter.position.set_target(setter.home_center + np.array([0.0, 0.0, 0.05]))
    controller = setter.controller

    def tick() -> Any:
        return controller.compute_velocity(config, dt)

    def step() -> None:
        config.update(config.integrate(tick().q_dot, dt))

    return Loop("setter dual Panda", step, tick)


def readme_loop(dt: float = 0.002) -> Loop:
    """The README's single Panda: hand pose and posture under ``PANDA.motion_limit``, the hand's
    target 10 cm on and 10 cm down."""
    import example_robot_data

    from wbc import Configuration, Controller, FrameTask, PostureTask
    from wbc.limits import PANDA

    panda = example_robot_data.load("panda")
    fingers = [panda.model.getJointId(f"panda_finger_joint{i}") for i in (1, 2)]
    model = pin.buildReducedModel(panda.model, fingers, panda.q0)
    config = Configuration(model, panda.q0[:7])
    hand = FrameTask(config, "panda_hand_tcp")
    posture = PostureTask(config, gain=1.0)
    controller = Controller(config, [hand, posture], limits=[PANDA.motion_limit(model)])
    hand.set_target(pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.1])) * hand.target)

    def tick() -> Any:
        return controller.compute_velocity(config, dt)

    def step() -> None:
        config.update(config.integrate(tick().q_dot, dt))

    return Loop("README Panda, motion limit", step, tick)


def reach_loop(dt: float = 0.002) -> Loop:
    """``examples/panda_reach.py``'s single Panda: position > orientation > posture under the
    Panda's published limits as one ``MotionLimit`` (the stack the README's cold-start figure
    is measured on)."""
    from examples.panda_reach import build_reach

    config, *_, controller = build_reach()

    def tick() -> Any:
        return controller.compute_velocity(config, dt)

    def step() -> None:
        config.update(config.integrate(tick().q_dot, dt))

    return Loop("examples/panda_reach.py", step, tick)


def per_tick(loop: Loop, warm: int = 20, ticks: int = 20) -> CallCounts:
    """The calls of ``ticks`` ticks after ``warm`` steps, summed (each tick counted alone, the
    integration between them not)."""
    for _ in range(warm):
        loop.step()
    dispatched: Counter[str] = Counter()
    pinocchio: Counter[str] = Counter()
    for _ in range(ticks):
        result, counts = count_calls(loop.tick)
        dispatched.update(counts.dispatches)
        pinocchio.update(counts.pinocchio)
        loop.step()
    del result
    return CallCounts(dispatched, pinocchio)


def main() -> int:
    ticks = 20
    for make in (setter_loop, readme_loop, reach_loop):
        loop = make()
        counts = per_tick(loop, ticks=ticks)
        total = sum(counts.dispatches.values()) / ticks
        calls = sum(counts.pinocchio.values()) / ticks
        print(f"{loop.name}: {total:g} dispatches, {calls:g} Pinocchio calls per tick")
        for name, count in sorted(counts.dispatches.items()):
            print(f"  {count / ticks:5.2f}  {name}")
        for name, count in sorted(counts.pinocchio.items()):
            print(f"  {count / ticks:5.2f}  pinocchio.{name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
