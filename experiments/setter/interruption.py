"""Ctrl-C (SIGINT) and SIGTERM as an episode's ending, not a crash.

While an :class:`Interruption` is entered, the first SIGINT or SIGTERM is only noted (Python runs
the handler between two bytecodes, so never inside a compiled kernel, where an exception would
surface as ``SystemError``). The episode loop asks it after each control tick
(:class:`~experiments.setter.loop.EpisodeLoop`'s ``interrupt``) and ends the episode through its own
braking; the command line then writes the summary and the log, with ``"ended": "interrupted"``,
and exits with ``128 + the signal's number`` (130 for SIGINT, 143 for SIGTERM, the shell's
convention). Later signals are noted too: the braking is bounded
(:data:`~experiments.setter.act.braking.MAX_BRAKING_TICKS`), so the run ends anyway.

Every simulated world uses it, ``--sim franka``'s lockstep arms included (the braking runs
through their driver, whose last command finishes the motion). A real pair (``--robot-ip``) stops
its arm processes itself (:mod:`experiments.franka.run_pair`) and does not use this.
"""

from __future__ import annotations

import signal
from types import FrameType, TracebackType
from typing import Any

#: The signals that end an episode.
SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interruption:
    """A context that turns SIGINT and SIGTERM into a request to end the episode; calling it
    says whether one came (the loop's ``interrupt``)."""

    def __init__(self) -> None:
        #: The first signal that came (e.g. ``signal.SIGINT``), else None.
        self.signal: signal.Signals | None = None
        self._previous: dict[signal.Signals, Any] = {}

    def __call__(self) -> bool:
        return self.signal is not None

    @property
    def exit_status(self) -> int:
        """The process's exit status after the interruption: 128 + the signal's number."""
        if self.signal is None:
            raise RuntimeError("no signal came: the run was not interrupted")
        return 128 + int(self.signal)

    def _note(self, number: int, frame: FrameType | None) -> None:
        if self.signal is None:
            self.signal = signal.Signals(number)

    def __enter__(self) -> Interruption:
        for number in SIGNALS:
            self._previous[number] = signal.signal(number, self._note)
        return self

    def release(self) -> None:
        """Give SIGINT and SIGTERM back their previous handlers (again: nothing)."""
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous.clear()

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        self.release()
