"""The main process's side of a pair: :class:`ArmPair` starts one arm process per arm
(:func:`~experiments.franka.arm_process.arm_main`, ``spawn``), sends them requests, writes their
setpoints and reads their published states, and never waits inside an arm's cycle.

Starting follows the FCI's needs: both arms are connected and configured first, both poses read
(``read_once``), then both motions are requested at once (:meth:`ArmPair.start_motion`), so that
neither arm waits for the other's TCP exchanges with no command. Stopping sets the pair's stop
flag: each arm ramps to zero within its limits and finishes its motion (:meth:`ArmPair.stop_motion`).
An arm process that stops publishing (its robot gone) is flagged by the main process
(:meth:`ArmPair.check_alive`), so that the other arm brakes without waiting for libfranka's 1 s
timeout.
"""

from __future__ import annotations

import multiprocessing
import queue
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .arm_cycle import BRAKING_REASONS
from .arm_process import ArmConnection, Event, arm_main
from .arm_state import ARMS
from .backend import ArmConfiguration
from .cycle_kernels import OTHER_STOPPED as OTHER_STOPPED_CODE
from .errors import RobotStoppedError, StopReason
from .shared import (
    FLAG_SIZE,
    FLAG_STOP,
    ArmChannels,
    Phase,
    Setpoint,
    SetpointRing,
    state_field,
)

#: The braking message of an arm that stopped because the other one did
#: (:data:`~.arm_cycle.BRAKING_REASONS`).
OTHER_STOPPED = BRAKING_REASONS[OTHER_STOPPED_CODE]
#: A moving arm whose state has not changed for this long (s, wall) is taken as gone.
SILENCE = 0.1


@dataclass(frozen=True)
class Published:
    """An arm's newest published state: its ``sequence`` and the values (module
    :mod:`~experiments.franka.shared`); fields by name through :meth:`field`."""

    sequence: float
    values: NDArray[np.float64]

    def field(self, name: str) -> NDArray[np.float64]:
        """A field, e.g. ``q`` (7,)."""
        return state_field(self.values, name)

    @property
    def time(self) -> float:
        """The robot's clock (s)."""
        return float(self.values[0])

    @property
    def phase(self) -> float:
        """The arm process's :class:`~.shared.Phase`."""
        return float(self.field("phase")[0])


@dataclass(frozen=True)
class ArmEnding:
    """How an arm's motion ended: ``arm``, ``reason`` (a :class:`StopReason` value or
    ``finished``), libfranka's or the process's ``message``, and when the main process
    ``heard`` of it (s, ``time.perf_counter``)."""

    arm: str
    reason: str
    message: str
    heard: float = 0.0

    @property
    def consequence(self) -> bool:
        """The arm braked because of something else: the other arm stopped, or the setter went
        quiet (the watchdog)."""
        return self.message == OTHER_STOPPED or self.message.startswith("watchdog")

    def as_dict(self) -> dict[str, str]:
        """JSON-friendly form."""
        return {"arm": self.arm, "reason": self.reason, "message": self.message}


def first_cause(endings: Sequence[ArmEnding | None]) -> ArmEnding | None:
    """The stop that stopped the pair among ``endings`` (None: no arm stopped; a finished motion
    is no stop): a cause before a :attr:`~ArmEnding.consequence`, then the first heard."""
    stops = [e for e in endings if e is not None and e.reason != "finished"]
    return min(stops, key=lambda e: (e.consequence, e.heard)) if stops else None


class ArmPair:
    """Two arm processes (module docstring): ``connections`` left then right; each writes its
    per-cycle log to ``log_folder / "<arm>.npz"`` (``capacity`` cycles at most)."""

    def __init__(
        self, connections: Sequence[ArmConnection], log_folder: Path, capacity: int
    ) -> None:
        if len(connections) != 2:
            raise ValueError(f"a pair is two arms, got {len(connections)}")
        context = multiprocessing.get_context("spawn")
        flags = context.RawArray("d", FLAG_SIZE)
        self.channels = [ArmChannels.allocate(context, flags) for _ in ARMS]
        self.flags = self.channels[0].flag_view()
        self.rings = [SetpointRing(channel.setpoint_block()) for channel in self.channels]
        self.states = [channel.state_block() for channel in self.channels]
        self.requests = [context.Queue() for _ in ARMS]
        self.events = context.Queue()
        self.log_paths = [Path(log_folder) / f"{arm}.npz" for arm in ARMS]
        self.processes = [
            context.Process(
                target=arm_main,
                daemon=True,
                name=f"arm-{arm}",
                args=(
                    i,
                    connection,
                    self.channels[i],
                    self.requests[i],
                    self.events,
                    str(self.log_paths[i]),
                    capacity,
                ),
            )
            for i, (arm, connection) in enumerate(zip(ARMS, connections, strict=True))
        ]
        #: How each arm's last motion ended (None: moving or not yet started).
        self.endings: list[ArmEnding | None] = [None, None]
        self.moving = [False, False]
        self._heard = [(0.0, time.perf_counter())] * 2

    def start(self, timeout: float = 30.0) -> None:
        """Start both processes; each connects and publishes its arm's state."""
        for process in self.processes:
            process.start()
        self._await("ready", timeout)

    def configure(self, configurations: Sequence[ArmConfiguration], timeout: float = 10.0) -> None:
        """Configure both arms (outside a motion)."""
        for request, configuration in zip(self.requests, configurations, strict=True):
            request.put(("configure", configuration))
        self._await("configured", timeout)

    def read(self, timeout: float = 10.0) -> list[Published]:
        """Both arms' states by ``read_once`` (outside a motion)."""
        for request in self.requests:
            request.put(("read", None))
        self._await("read", timeout)
        return self.newest()

    def newest(self) -> list[Published]:
        """Both arms' newest published states."""
        return [Published(*block.read_waiting()) for block in self.states]

    def start_motion(self, timeout: float = 10.0) -> list[Published]:
        """Start both motions at once; returns both first moving states."""
        self.flags[FLAG_STOP] = 0.0
        self.endings = [None, None]
        for ring in self.rings:
            ring.clear()
        for request in self.requests:
            request.put(("move", None))
        self._await("moving", timeout)
        self.moving = [True, True]
        deadline = time.perf_counter() + timeout
        while True:
            self.check_alive()
            states = self.newest()
            if all(s.phase == Phase.MOVING for s in states):
                self._heard = [(s.sequence, time.perf_counter()) for s in states]
                return states
            if time.perf_counter() > deadline:
                raise RobotStoppedError("left", "the motions did not start", StopReason.OTHER)
            time.sleep(0.0005)

    def write(self, index: int, setpoint: Setpoint) -> None:
        """Arm ``index``'s new setpoint (its clock)."""
        self.rings[index].write(setpoint)

    def check_alive(self) -> None:
        """Collect the arms' events; raise :class:`RobotStoppedError` when a motion ended or a
        moving arm went silent (its fault flag is raised: the other arm brakes)."""
        self._collect()
        now = time.perf_counter()
        for i, block in enumerate(self.states):
            if not self.moving[i]:
                continue
            got = block.read()  # None: a write under way, so the arm is alive
            sequence = got[0] if got is not None else -1.0
            if sequence != self._heard[i][0]:
                self._heard[i] = (sequence, now)
            elif now - self._heard[i][1] > SILENCE and self.endings[i] is None:
                self.flags[1 + i] = 1.0
                message = f"no state from the {ARMS[i]} arm for {now - self._heard[i][1]:.2f} s"
                self.endings[i] = ArmEnding(ARMS[i], str(StopReason.NETWORK), message, now)
        ending = first_cause(self.endings)
        if ending is not None:
            raise RobotStoppedError(ending.arm, ending.message, StopReason(ending.reason))

    def stop_motion(self, timeout: float = 3.0) -> list[ArmEnding | None]:
        """Both arms ramp to zero and finish their motions; returns how each ended (None: no
        answer within ``timeout``)."""
        self.flags[FLAG_STOP] = 1.0
        deadline = time.perf_counter() + timeout
        while any(self.moving) and time.perf_counter() < deadline:
            self._collect(0.01)
        return list(self.endings)

    def recover(self, timeout: float = 10.0) -> None:
        """``automatic_error_recovery`` on both arms (after a stop)."""
        for request in self.requests:
            request.put(("recover", None))
        self._await("recovered", timeout)

    def close(self, timeout: float = 5.0) -> None:
        """Stop any motion, end both processes (their logs are written)."""
        if any(self.moving):
            self.stop_motion()
        for process, request in zip(self.processes, self.requests, strict=True):
            if process.is_alive():
                request.put(("quit", None))
        for process in self.processes:
            process.join(timeout)
            if process.is_alive():
                process.terminate()
                process.join(1.0)

    def _collect(self, wait: float = 0.0) -> list[Event]:
        found: list[Event] = []
        while True:
            try:
                event = (
                    self.events.get(timeout=wait)
                    if wait and not found
                    else (self.events.get_nowait())
                )
            except queue.Empty:
                return found
            found.append(event)
            if event.kind in ("ended", "failed"):
                self.moving[event.index] = False
                earlier = self.endings[event.index]
                if earlier is None or earlier.reason == str(StopReason.NETWORK):
                    self.endings[event.index] = ArmEnding(
                        ARMS[event.index], event.reason, event.message, time.perf_counter()
                    )

    def _await(self, kind: str, timeout: float) -> None:
        waiting = {0, 1}
        deadline = time.perf_counter() + timeout
        while waiting:
            left = deadline - time.perf_counter()
            if left <= 0:
                arm = ARMS[min(waiting)]
                raise RobotStoppedError(arm, f"no answer to '{kind}' within {timeout:g} s")
            for event in self._collect(min(left, 0.05)):
                if event.kind == "failed":
                    if event.reason == "realtime":
                        from .fr3_backend import RealtimeKernelError

                        raise RealtimeKernelError(event.message)
                    raise RobotStoppedError(ARMS[event.index], event.message, _reason(event.reason))
                if event.kind == kind:
                    waiting.discard(event.index)


def _reason(value: str) -> StopReason:
    try:
        return StopReason(value)
    except ValueError:
        return StopReason.OTHER
