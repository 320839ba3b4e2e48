"""Errors raised by the ball-setter scenario (ball world, contact, planner, trajectories)."""

from wbc import InvalidArgumentError, WbcError


class ScenarioError(InvalidArgumentError):
    """A scenario input is invalid: a bad shape, a non-finite number or an out-of-range value.

    The message says which input was wrong and which values are valid. It belongs to the one
    hierarchy rooted at :class:`wbc.WbcError` (via ``InvalidArgumentError``, itself a
    ``ValueError``), so callers can catch either.
    """


class CheckpointError(InvalidArgumentError):
    """A study's checkpoint (``rows.csv``) cannot be read back: the message names the file, its
    line and what to do."""


class EpisodeHaltedError(WbcError):
    """A world ended the episode in the middle of a tick: its robots stopped themselves (a real
    arm's abort: ``ending`` ``aborted``) or the run was interrupted (``interrupted``). The loop
    ends the control ticks there without its own braking (the world stops its arms itself) and
    keeps the log (:class:`~experiments.setter.loop.EpisodeLoop`)."""

    ending = "aborted"
