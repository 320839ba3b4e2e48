"""One process per arm, clocked by its own robot: :func:`arm_main`, started by
:class:`~experiments.franka.pair.ArmPair` with multiprocessing's ``spawn``.

The process opens its :class:`~experiments.franka.backend.ArmBackend` (an :class:`ArmConnection`
says which), publishes the arm's state, then serves the main process's requests, one at a time,
from a queue (none of them inside a motion's cycle): ``configure``, ``read`` (``read_once``),
``move`` (one motion, every cycle :class:`~experiments.franka.arm_cycle.ArmCycle`), ``recover``
(``automatic_error_recovery``) and ``quit``. It answers each with an event. It ignores SIGINT
(Ctrl-C in a terminal reaches the whole process group): the main process decides, and the arm
brakes when asked, when the other arm stops or when its setpoints go stale. Every cycle of every
motion is logged into a buffer allocated at the start and written at the end, however the
process ends.
"""

from __future__ import annotations

import signal
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .arm_cycle import LOG_WIDTH, ArmCycle, Brake, Tracker
from .arm_state import ARMS, ArmState
from .backend import ArmBackend, RobotModel
from .errors import RobotStoppedError, StopReason
from .limits import arm_limits
from .shared import STATE_FIELDS, STATE_SIZE, ArmChannels, Phase, SeqBlock


@dataclass(frozen=True)
class ArmConnection:
    """What an arm process connects to: the ``arm`` (``left`` / ``right``), the robot's
    ``address``, its ``model`` and whether libfranka enforces real time (``realtime``)."""

    arm: str
    address: str
    model: RobotModel
    realtime: bool = True

    def open(self) -> ArmBackend:
        """Connect: the backend of this arm's generation."""
        if self.model is RobotModel.FR3:
            from .fr3_backend import FR3Backend

            return FR3Backend(self.arm, self.address, self.realtime)
        from .panda_backend import PandaBackend

        return PandaBackend(self.address, self.arm, self.realtime)


@dataclass(frozen=True)
class Event:
    """An arm process's answer: the arm ``index``, what happened (``kind``: ``ready``,
    ``configured``, ``read``, ``moving``, ``ended``, ``recovered``, ``failed``, ``quit``), and for
    an ending the ``reason`` and libfranka's ``message``."""

    index: int
    kind: str
    reason: str = ""
    message: str = ""


def publish_idle(block: SeqBlock, state: ArmState, phase: float = Phase.IDLE) -> None:
    """Publish a state read outside a motion."""
    values = np.zeros(STATE_SIZE)
    values[:5] = (state.time, 0.0, state.success_rate, 0.0, phase)
    for name in ("q", "dq", "q_d", "dq_d", "tau_J", "tau_ext", "wrench_ext"):
        offset, length = STATE_FIELDS[name]
        values[offset : offset + length] = getattr(state, name)
    block.write(values)


def arm_main(
    index: int,
    connection: ArmConnection,
    channels: ArmChannels,
    requests: Any,
    events: Any,
    log_path: str,
    capacity: int,
) -> None:
    """The arm process (module docstring); ``capacity``: the log's rows (cycles, all motions)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    log = np.full((capacity, LOG_WIDTH), np.nan)
    row, motion = 0, 0
    states, setpoints, flags = (
        channels.state_block(),
        channels.setpoint_block(),
        channels.flag_view(),
    )
    limits = arm_limits(connection.model)
    brake = Brake(limits.acceleration, limits.jerk)
    tracker = Tracker(limits.acceleration, limits.jerk, limits.envelope, limits.velocity)
    try:
        backend = connection.open()
        publish_idle(states, backend.read_once())
        events.put(Event(index, "ready"))
        while True:
            kind, payload = requests.get()
            if kind == "configure":
                backend.configure(payload)
                events.put(Event(index, "configured"))
            elif kind == "read":
                publish_idle(states, backend.read_once())
                events.put(Event(index, "read"))
            elif kind == "move":
                cycle = ArmCycle(index, setpoints, states, flags, brake, tracker, log, motion, row)
                events.put(Event(index, "moving"))
                try:
                    backend.run_velocity_motion(cycle)
                except RobotStoppedError as stopped:
                    flags[1 + index] = 1.0
                    events.put(Event(index, "ended", str(stopped.reason), stopped.message))
                else:
                    how = cycle.braking or "finished"
                    reason = "finished" if how == "stop requested" else str(StopReason.BRAKED)
                    events.put(Event(index, "ended", reason, how))
                row, motion = cycle.row, motion + 1
                publish_idle(states, backend.read_once(), Phase.ENDED)
            elif kind == "recover":
                backend.recover()
                flags[1 + index] = 0.0
                events.put(Event(index, "recovered"))
            else:
                events.put(Event(index, "quit"))
                break
    except RobotStoppedError as stopped:
        flags[1 + index] = 1.0
        events.put(Event(index, "failed", str(stopped.reason), stopped.message))
    except BaseException as error:
        flags[1 + index] = 1.0
        kind = "realtime" if type(error).__name__ == "RealtimeKernelError" else "other"
        events.put(Event(index, "failed", kind, f"{type(error).__name__}: {error}"))
    finally:
        path = Path(log_path)
        path.parent.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(
            path, cycles=log[:row], columns=np.array(log_columns()), arm=ARMS[index]
        )


def log_columns() -> list[str]:
    """The names of the per-cycle log's columns (:data:`~.arm_cycle.LOG_WIDTH`)."""
    names = []
    for name, (_, length) in STATE_FIELDS.items():
        names += [name] if length == 1 else [f"{name}_{k}" for k in range(length)]
    return names + [f"target_{k}" for k in range(7)] + ["motion"]
