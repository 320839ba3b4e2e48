"""The Panda (FER) backend against panda-py's installed libfranka 0.9.2: every robot call it makes
exists with that signature on the installed class (pybind11's signatures), its motion runs with
the real RobotState, Duration, JointVelocities and motion_finished through a stand-in robot (no
emulator speaks the FER's protocol), and a refused connection is libfranka's own."""

from __future__ import annotations

import inspect
import re
from typing import Any

import numpy as np
import pytest

from experiments.franka.backend import ArmBackend, ArmConfiguration, Load, RobotModel
from experiments.franka.errors import RobotStoppedError
from experiments.franka.panda import (
    CARTESIAN_THRESHOLDS,
    FRANKA_STIFFNESS,
    JOINT_THRESHOLDS,
    MAX_CUTOFF,
)
from experiments.franka.panda_backend import PandaBackend

franka = pytest.importorskip("panda_py.libfranka")

SIGNATURE = re.compile(r"^(?:\d+\. )?(\w+)\((.*)\) -> ", re.MULTILINE)
FIXED_SIZE = re.compile(r"FixedSize\((\d+)\)")


def signatures(function: Any) -> list[list[tuple[str, bool, int | None]]]:
    """Each overload's parameters after ``self`` as (name, has a default, fixed size or None),
    from pybind11's docstring of an installed function."""
    found = []
    for _, params in SIGNATURE.findall(function.__doc__ or ""):
        names = []
        for param in re.split(r", (?=\w+:)", params):
            name = param.split(":")[0].strip()
            size = FIXED_SIZE.search(param)
            if name and name != "self":
                names.append((name, "=" in param, int(size.group(1)) if size else None))
        found.append(names)
    return found


def fits(function: Any, args: tuple[Any, ...], kwargs: dict[str, Any]) -> bool:
    """Whether a call with ``args`` and ``kwargs`` binds to one overload of ``function``, every
    list of the size the overload declares."""
    for params in signatures(function):
        names = [name for name, _, _ in params]
        if len(args) > len(params) or any(name not in names[len(args) :] for name in kwargs):
            continue
        given = dict(zip(names, args, strict=False)) | kwargs
        sizes_fit = all(
            size is None or not isinstance(given[name], list) or len(given[name]) == size
            for name, _, size in params
            if name in given
        )
        if sizes_fit and all(name in given or default for name, default, _ in params):
            return True
    return False


class StandInState:
    """Stands in for ``panda_py.libfranka.RobotState`` (it has no Python constructor): exactly
    the installed class's fields, each of the size its pybind11 signature declares
    (``FixedSize(n)`` lists of seeded numbers, floats), nothing more."""

    def __init__(self, seed: int) -> None:
        rng = np.random.default_rng(seed)
        for name in dir(franka.RobotState):
            field = getattr(franka.RobotState, name)
            if name.startswith("_") or not isinstance(field, property):
                continue
            doc = field.fget.__doc__ or ""
            size = FIXED_SIZE.search(doc)
            if size is not None:
                setattr(self, name, list(rng.normal(size=int(size.group(1)))))
            elif doc.rstrip().endswith("-> float"):
                setattr(self, name, float(rng.uniform()))


class StandInRobot:
    """Stands in for ``panda_py.libfranka.Robot`` where a call needs a robot: it records every
    call, and its motion calls the callback with :class:`StandInState` and real ``Duration``
    objects and checks that it returns real ``JointVelocities``."""

    def __init__(self, address: str, **kwargs: Any) -> None:
        self.calls: list[tuple[str, tuple[Any, ...], dict[str, Any]]] = [
            ("__init__", (address,), kwargs)
        ]
        self.commands: list[Any] = []
        self.fail_with: str | None = None

    def __getattr__(self, name: str) -> Any:
        def record(*args: Any, **kwargs: Any) -> Any:
            self.calls.append((name, args, kwargs))
            if self.fail_with is not None:
                raise RuntimeError(self.fail_with)
            if name == "read_once":
                return StandInState(0)
            if name == "control_joint_velocity":
                callback = args[0]
                for tick in range(100):
                    command = callback(StandInState(tick), franka.Duration(1 if tick else 0))
                    assert isinstance(command, franka.JointVelocities)
                    self.commands.append(command)
                    if command.motion_finished:
                        return None
                raise AssertionError("the motion never finished")
            return None

        return record


CONFIGURATION = ArmConfiguration(
    JOINT_THRESHOLDS, CARTESIAN_THRESHOLDS, FRANKA_STIFFNESS,
    Load(0.25, (0.0, 0.0, 0.05), ((1e-3, 0.0, 0.0), (0.0, 1e-3, 0.0), (0.0, 0.0, 2e-3))),
)  # fmt: skip


class RampCycle:
    """A cycle function: 0.01 rad/s on joint 1 for ``ticks`` cycles, then an exact zero that
    finishes the motion; it remembers the durations it was given and the cycles recorded."""

    def __init__(self, ticks: int) -> None:
        self.ticks, self.seen, self.recorded = ticks, [], 0

    def __call__(self, state, period):
        self.seen.append(period)
        assert len(state.q) == 7 and len(state.O_F_ext_hat_K) == 6
        finished = len(self.seen) > self.ticks
        return (np.zeros(7) if finished else np.eye(7)[0] * 0.01), finished

    def record(self, state, period):
        self.recorded += 1


def ramp_cycle(ticks: int):
    cycle = RampCycle(ticks)
    return cycle, cycle.seen


@pytest.fixture
def backend() -> PandaBackend:
    return PandaBackend("127.0.0.2", "left", realtime=True, robot_factory=StandInRobot)


def test_it_is_an_arm_backend_for_a_panda(backend):
    checked: ArmBackend = backend  # mypy checks the protocol; here the methods' parameters
    for name in ("configure", "read_once", "run_velocity_motion", "recover", "stop"):
        ours, protocol = getattr(type(checked), name), getattr(ArmBackend, name)
        assert (
            inspect.signature(ours).parameters.keys()
            == inspect.signature(protocol).parameters.keys()
        ), name
    assert backend.model is RobotModel.PANDA


def test_every_call_exists_with_that_signature_on_the_installed_robot(backend):
    robot = backend._robot
    backend.configure(CONFIGURATION)
    backend.read_once()
    backend.run_velocity_motion(ramp_cycle(3)[0])
    backend.recover()
    backend.stop()
    made = {name for name, _, _ in robot.calls}
    assert made == {
        "__init__", "set_collision_behavior", "set_joint_impedance", "set_load", "read_once",
        "control_joint_velocity", "automatic_error_recovery", "stop",
    }  # fmt: skip
    for name, args, kwargs in robot.calls:
        function = getattr(franka.Robot, name)
        assert fits(function, args, kwargs), (name, args, kwargs, signatures(function))
    assert robot.calls[0][2] == {"realtime_config": franka.RealtimeConfig.kEnforce}


def test_the_motion_runs_without_libfrankas_rate_limiter_and_low_pass(backend):
    cycle, seen = ramp_cycle(3)
    backend.run_velocity_motion(cycle)
    assert cycle.recorded == len(seen)  # every cycle recorded
    (name, args, kwargs) = backend._robot.calls[-1]
    assert name == "control_joint_velocity"
    assert args[1] == franka.ControllerMode.kJointImpedance
    assert kwargs == {"limit_rate": False, "cutoff_frequency": MAX_CUTOFF}
    commands = backend._robot.commands
    assert [c.motion_finished for c in commands] == [False, False, False, True]
    assert list(commands[0].dq) == [0.01, 0, 0, 0, 0, 0, 0]
    assert list(commands[-1].dq) == [0.0] * 7  # the last command is an exact zero
    assert seen == [0.0, 0.001, 0.001, 0.001]  # libfranka's Duration, in seconds


def test_the_load_is_sent_row_major(backend):
    backend.configure(CONFIGURATION)
    (_, args, _) = next(call for call in backend._robot.calls if call[0] == "set_load")
    assert args == (0.25, [0.0, 0.0, 0.05], [1e-3, 0.0, 0.0, 0.0, 1e-3, 0.0, 0.0, 0.0, 2e-3])


def test_the_state_is_read_from_the_installed_robot_states_fields(backend):
    state = backend.read_once()  # an AttributeError if ArmState read a field it does not have
    raw = StandInState(0)
    np.testing.assert_array_equal(state.q, raw.q)
    np.testing.assert_array_equal(state.tau_ext, raw.tau_ext_hat_filtered)
    np.testing.assert_array_equal(state.wrench_ext, raw.O_F_ext_hat_K)
    assert state.q.shape == state.dq_d.shape == state.tau_J.shape == (7,)
    assert isinstance(raw.control_command_success_rate, float)


def test_libfranka_failures_leave_as_robot_stopped_with_their_message(backend):
    message = 'libfranka: Move command aborted: motion aborted by reflex! ["joint_reflex"]'
    backend._robot.fail_with = message
    for call in (backend.read_once, backend.recover, backend.stop):
        with pytest.raises(RobotStoppedError) as stopped:
            call()
        assert stopped.value.arm == "left" and stopped.value.message == message
    with pytest.raises(RobotStoppedError):
        backend.run_velocity_motion(ramp_cycle(3)[0])


def test_an_exception_of_the_cycle_function_leaves_unchanged(backend):
    class Raising(RampCycle):
        def __call__(self, state, period):
            raise KeyboardInterrupt

    cycle = Raising(3)

    with pytest.raises(KeyboardInterrupt):
        backend.run_velocity_motion(cycle)


def test_a_refused_connection_is_libfrankas_own_error():
    # the installed libfranka 0.9.2 connects over TCP: a closed loopback port refuses at once
    with pytest.raises(RobotStoppedError, match="libfranka: Connection to FCI refused") as stopped:
        PandaBackend("127.0.0.9", "right", realtime=False)
    assert stopped.value.arm == "right"


def test_the_signature_reader_reads_pybind11_docstrings():
    params = signatures(franka.Robot.control_joint_velocity)
    assert params == [
        [("motion_generator_callback", False, None), ("controller_mode", True, None),
         ("limit_rate", True, None), ("cutoff_frequency", True, None)],
    ]  # fmt: skip
    assert not fits(franka.Robot.set_load, (1.0,), {})
    assert not fits(franka.Robot.set_load, (1.0, [0.0] * 3, [0.0] * 3), {})  # inertia: 9
    assert fits(franka.Robot.set_load, (1.0, [0.0] * 3, [0.0] * 9), {})
    assert not fits(franka.Robot.stop, (), {"hard": True})
    assert len(signatures(franka.Robot.set_collision_behavior)) == 2


def test_without_panda_py_the_error_names_what_to_install(monkeypatch):
    import sys

    from experiments.setter.errors import ScenarioError

    monkeypatch.setitem(sys.modules, "panda_py", None)  # import panda_py fails
    with pytest.raises(ScenarioError, match=r"pip install 'wbc-pinocchio\[panda\]'"):
        PandaBackend("127.0.0.2", "left", robot_factory=StandInRobot)
