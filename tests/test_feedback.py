"""What the setter reads back: the measured q, the setpoints q_d, or q with the closed chain
closed on q_d (its error there is the setpoints' chain error)."""

from __future__ import annotations

import numpy as np
import pytest

from experiments.setter.act.feedback import ReadBack
from experiments.setter.act.setter import BallSetter, SetterSettings


class _Servoed:
    """A world whose servos' setpoints differ from the measured joint positions."""

    def __init__(self, q: np.ndarray, q_d: np.ndarray) -> None:
        self.q, self.q_d = q, q_d

    def joint_positions(self) -> np.ndarray:
        return self.q

    def desired_positions(self) -> np.ndarray:
        return self.q_d


@pytest.mark.parametrize("feedback", ["chain-setpoint", "setpoint", "measured"])
def test_read_back_closes_the_chain_where_the_feedback_says(dual_panda, feedback):
    """chain-setpoint: the configuration is the measured q and the chain's error there is the
    chain error of the setpoints (reference: a plain setter at q_d); setpoint: everything at q_d;
    measured: everything at q."""
    rng = np.random.default_rng(8)
    q = dual_panda.q_home.copy()
    q_d = q + rng.normal(0.0, 2e-3, q.size)  # setpoints off the chain by a few mrad
    setter = BallSetter(dual_panda, SetterSettings(feedback=feedback), gravity=9.81)
    ReadBack(setter)(_Servoed(q, q_d))
    at_setpoints = BallSetter(dual_panda, SetterSettings(feedback="measured"), gravity=9.81)
    at_setpoints.measure(q_d)
    at_measured = BallSetter(dual_panda, SetterSettings(feedback="measured"), gravity=9.81)
    at_measured.measure(q)
    expected = {"chain-setpoint": at_setpoints, "setpoint": at_setpoints,
                "measured": at_measured}[feedback]  # fmt: skip
    error = setter.chain.compute_error(setter.config)
    np.testing.assert_allclose(error, expected.chain.compute_error(expected.config), atol=1e-9)
    assert np.linalg.norm(error) > 1e-4 or feedback == "measured"
    np.testing.assert_array_equal(setter.config.q, q_d if feedback == "setpoint" else q)
