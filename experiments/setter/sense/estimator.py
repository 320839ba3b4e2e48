"""The ball's state from camera pictures: a least-squares fit of the ballistic model (issue 14).

Between two paddle impacts the ball flies p(t) = p_r + v_r tau - g tau^2 / 2 e_z with
tau = t - t_r (t_r: the last reset). Each axis is linear in (p_r, v_r), so the estimate is the
weighted least-squares solution over every picture since the reset, plus (optionally) a prior
from the reset, e.g. the pre-impact estimate reflected at the paddle. With noise sigma and a
prior of covariance diag(s_p^2, s_v^2) per axis, the normal equations are scaled by sigma^2:

    A = sigma^2 P0^-1 + sum_k [1 tau_k]^T [1 tau_k],   b = sigma^2 P0^-1 x0 + sum_k [1 tau_k]^T y_k

(y_k: the measurement with gravity's share taken out). Noiseless pictures (sigma = 0) weigh the
prior 0: two pictures give the exact state. The posterior covariance is sigma^2 A^-1, the same
for the three axes.
"""

from __future__ import annotations

import math

import numpy as np

from experiments.setter.physics.ball import BallState, ballistic_state, check_positive

#: Below this determinant of A (relative to its scale) the fit is undetermined: the prior holds.
_SINGULAR = 1e-12


class BallisticFit:
    """Least-squares ballistic fit since the last :meth:`reset` (see the module docstring)."""

    def __init__(self, gravity: float, noise: float) -> None:
        self.gravity = check_positive(gravity, "gravity")
        self.noise = float(noise)
        self.reset(0.0, None)

    def reset(
        self,
        t: float,
        prior: BallState | None,
        position_std: float = math.inf,
        velocity_std: float = math.inf,
    ) -> None:
        """Forget every picture; start again at time ``t`` with ``prior`` (None: no prior)."""
        self.t_ref = float(t)
        self.prior = prior
        self.samples = 0
        s2 = self.noise**2
        weights = (
            [0.0, 0.0]
            if prior is None or s2 == 0.0
            else [s2 / position_std**2, s2 / velocity_std**2]
        )
        self._a = np.diag(weights)
        self._b = np.zeros((2, 3))
        if prior is not None:
            self._b = np.diag(weights) @ np.vstack([prior.position, prior.velocity])
        self._prior_std = (position_std, velocity_std)

    def add(self, t: float, position: np.ndarray) -> None:
        """One picture taken at time ``t`` (s, >= the reset time)."""
        tau = float(t) - self.t_ref
        y = np.array(position, dtype=float)
        y[2] += 0.5 * self.gravity * tau * tau
        row = np.array([1.0, tau])
        self._a += np.outer(row, row)
        self._b += np.outer(row, y)
        self.samples += 1

    def _solved(self) -> np.ndarray | None:
        a = self._a
        determinant = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
        if abs(determinant) <= _SINGULAR * max(1.0, float(np.abs(a).max())) ** 2:
            return None
        return np.linalg.solve(a, self._b)

    @property
    def ready(self) -> bool:
        """Whether there is an estimate (a prior, or enough pictures)."""
        return self.prior is not None or self._solved() is not None

    def estimate(self, t: float) -> BallState | None:
        """The estimated ball at time ``t``; None before any estimate exists."""
        solved = self._solved()
        if solved is None:
            if self.prior is None:
                return None
            reference = self.prior
        else:
            reference = BallState(solved[0], solved[1])
        return ballistic_state(reference, float(t) - self.t_ref, self.gravity)

    def covariance(self) -> tuple[float, float]:
        """Standard deviations (position m, velocity m/s, per axis) at the reset time; inf if
        undetermined. Noiseless pictures: 0 once two are in."""
        if self._solved() is None:
            return self._prior_std
        if self.noise == 0.0:
            return 0.0, 0.0
        covariance = self.noise**2 * np.linalg.inv(self._a)
        return math.sqrt(covariance[0, 0]), math.sqrt(covariance[1, 1])

    def velocity_std(self, t: float) -> float:
        """Standard deviation of the velocity estimate (m/s per axis): constant over time in the
        ballistic model."""
        return self.covariance()[1]

    def position_std(self, t: float) -> float:
        """Standard deviation (m per axis) of the position estimate at time ``t``."""
        if self._solved() is None:
            p, v = self._prior_std
            tau = float(t) - self.t_ref
            return math.sqrt(p * p + (v * tau) ** 2) if math.isfinite(p + v) else math.inf
        if self.noise == 0.0:
            return 0.0
        covariance = self.noise**2 * np.linalg.inv(self._a)
        row = np.array([1.0, float(t) - self.t_ref])
        return math.sqrt(float(row @ covariance @ row))
