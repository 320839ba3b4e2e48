"""Errors raised by the ball-setter scenario (ball world, contact, planner, trajectories)."""


class ScenarioError(ValueError):
    """A scenario input is invalid: a bad shape, a non-finite number or an out-of-range value.

    The message says which input was wrong and which values are valid. It subclasses
    ``ValueError`` so callers that catch ``ValueError`` keep working.
    """
