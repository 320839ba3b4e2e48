"""Choosing the episode's simulator on a command line, and summarising what MuJoCo measured.

``--sim kinematic`` (the default) is :class:`~experiments.setter.world.KinematicWorld`;
``--sim mujoco`` is :class:`~experiments.mujoco.world.MujocoWorld`. :func:`signal_summary`
turns the MuJoCo signals of an episode's log into the summary's statistics.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.setter.ball import BallWorld
from experiments.setter.sweep import quantiles
from experiments.setter.world import World
from robots import DualPanda

#: The simulators a command line can choose.
SIMS = ("kinematic", "mujoco")


def sim_refusal(
    sim: str, dt: float, scenario: str = "random", solver: str = "qp", limits: str = "panda",
    restitution: float = 0.8, gravity: float = 9.81,
) -> str | None:  # fmt: skip
    """Why ``--sim`` cannot run this episode (one line), or None if it can: the checks made
    before anything is simulated (the restitution's reach takes two short bounces).

    MuJoCo's servo is a Panda's: it follows only commands within the Panda's limits, which
    only the ``qp`` hierarchy with the ``panda`` limits guarantees (the others' commands make it
    saturate and run away: the report throw with ``nullspace`` drifts 8 rad from its setpoint).
    """
    if sim != "mujoco":
        return None
    if solver != "qp" or limits != "panda":
        return (
            f"--sim mujoco runs a Panda's servo, which takes only commands within the Panda's "
            f"limits: it needs --solver qp --limits panda (got --solver {solver} --limits {limits})"
        )
    from .scene import PHYSICS_STEP

    steps = dt / PHYSICS_STEP
    if round(steps) < 1 or not math.isclose(steps, round(steps), rel_tol=1e-9):
        return (
            f"--sim mujoco needs --dt to be a whole number of its {PHYSICS_STEP:g} s physics "
            f"steps, got {dt:g} s"
        )
    if scenario == "collision":
        return "--sim mujoco has no obstacles in its scene: --scenario collision is kinematic only"
    from .contact import restitution_problem

    problem = restitution_problem(restitution, gravity=gravity)
    return None if problem is None else f"--sim mujoco --restitution: {problem}"


def make_simulator(sim: str, robot: DualPanda, ball_world: BallWorld, dt: float) -> World | None:
    """The world of ``sim`` (None for ``kinematic``: the episode's default world)."""
    if sim == "kinematic":
        return None
    from .world import MujocoWorld

    return MujocoWorld(robot, ball_world, dt)


def _quantiles(values: NDArray[np.float64]) -> dict[str, float | None]:
    """Median, p95 and max of the finite ``values`` (None without any)."""
    return quantiles(values[np.isfinite(values)], ("median", "p95", "max"), None)


def signal_summary(
    arrays: dict[str, NDArray[Any]], impacts: Sequence[Mapping[str, Any]] = ()
) -> dict[str, Any]:
    """The MuJoCo signals' statistics over the episode's ticks (braking included) and its
    paddle ``impacts`` (the log's entries); empty when the log has none (a kinematic run).

    ``torque_ratio_max``: the largest |applied joint torque| / tau_max on any physics step
    (<= 1 means every torque within tau_max); ``torque_demand_ratio_max``: the same before the
    tau_max clamp (> 1: the servo asked for more than the joint gives) and
    ``torque_saturated_ticks``, the ticks where it did; ``tracking_error`` (rad, the largest
    joint's |setpoint - q| per tick), ``weld_force`` (N) and ``weld_torque`` (N.m) norms per
    tick: median, p95, max; ``paddle_contact_steps`` / ``other_contact_steps``: physics steps
    with the ball on the paddle / on anything else; ``contact_duration`` (s) and
    ``contact_depth`` (m, the ball's penetration) of the paddle impacts: median, p95, max;
    ``physics_steps``, the physics steps taken, ``extra_physics_steps`` those beyond one per
    servo period (the finer steps around the ball's contacts) and
    ``extra_physics_steps_per_impact``; ``coarse_contact_steps``, normal-size physics steps
    with the ball touching something (0: every contact was resolved finely).
    """
    if "torque_ratio" not in arrays:
        return {}
    demand = np.nan_to_num(arrays["torque_demand_ratio"], nan=0.0)
    return {
        "torque_ratio_max": float(np.nanmax(arrays["torque_ratio"])),
        "torque_demand_ratio_max": float(np.max(demand)),
        "torque_saturated_ticks": int(np.sum(np.any(demand > 1.0, axis=1))),
        "tracking_error": _quantiles(np.max(np.abs(arrays["tracking_error"]), axis=1)),
        "weld_force": _quantiles(np.linalg.norm(arrays["weld_force"], axis=1)),
        "weld_torque": _quantiles(np.linalg.norm(arrays["weld_torque"], axis=1)),
        "paddle_contact_steps": int(np.nansum(arrays["paddle_contact"])),
        "other_contact_steps": int(np.nansum(arrays["other_contact"])),
        **_contact_statistics(arrays, impacts),
    }


def _contact_statistics(
    arrays: dict[str, NDArray[Any]], impacts: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """The impacts' contact durations and depths, and what the finer steps cost."""
    extra = int(np.nansum(arrays["extra_physics_steps"]))
    return {
        "contact_duration": _quantiles(_values(impacts, "contact_duration")),
        "contact_depth": _quantiles(_values(impacts, "contact_depth")),
        "physics_steps": int(np.nansum(arrays["physics_steps"])),
        "extra_physics_steps": extra,
        "extra_physics_steps_per_impact": extra / len(impacts) if impacts else None,
        "coarse_contact_steps": int(np.nansum(arrays["coarse_contact"])),
    }


def _values(impacts: Sequence[Mapping[str, Any]], key: str) -> NDArray[np.float64]:
    return np.array([float(impact[key]) for impact in impacts if key in impact])


def signal_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """Lines of the printed summary for the MuJoCo statistics (none for a kinematic run)."""
    if "torque_ratio_max" not in summary:
        return []

    def spread(name: str, scale: float = 1.0) -> str:
        q = summary[name]
        if q["median"] is None:
            return "n/a"
        return " / ".join(f"{scale * q[key]:.4g}" for key in ("median", "p95", "max"))

    return [
        ("max |torque| / tau_max (before clamp)",
         f"{summary['torque_ratio_max']:.4g} ({summary['torque_demand_ratio_max']:.4g}, "
         f"{summary['torque_saturated_ticks']} ticks saturated)"),
        ("tracking error median / p95 / max (mrad)", spread("tracking_error", 1e3)),
        ("weld force median / p95 / max (N)", spread("weld_force")),
        ("weld torque median / p95 / max (N.m)", spread("weld_torque")),
        ("ball contact steps: paddle, other",
         f"{summary['paddle_contact_steps']}, {summary['other_contact_steps']}"),
        ("paddle contact median / p95 / max (ms)", spread("contact_duration", 1e3)),
        ("paddle contact depth median / p95 / max (mm)", spread("contact_depth", 1e3)),
        ("physics steps (extra; per impact)",
         f"{summary['physics_steps']} ({summary['extra_physics_steps']}; "
         f"{_per_impact(summary['extra_physics_steps_per_impact'])})"),
        ("normal-size steps in contact", summary["coarse_contact_steps"]),
    ]  # fmt: skip


def _per_impact(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f}"
