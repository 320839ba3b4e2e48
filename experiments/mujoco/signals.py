"""Choosing the episode's simulator on a command line, and summarising what MuJoCo measured.

``--sim kinematic`` (the default) is :class:`~experiments.setter.physics.world.KinematicWorld`;
``--sim mujoco`` is :class:`~experiments.mujoco.world.MujocoWorld`; ``--sim franka`` is the same
MuJoCo arms behind libfranka's calls, each driven by a real pair's arm cycle
(:class:`~experiments.franka.lockstep_world.LockstepWorld`). :func:`signal_summary`
turns the MuJoCo signals of an episode's log into the summary's statistics.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from experiments.setter.act.settings import FEEDBACKS
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.world import World
from experiments.setter.stats import quantiles
from robots import DualPanda

from .options import (
    MENAGERIE_ARMATURE,
    MENAGERIE_DAMPING,
    CollisionThresholds,
    JointDynamics,
    SimOptions,
)
from .squeeze import internal_force_summary

#: The simulators a command line can choose.
SIMS = ("kinematic", "mujoco", "franka")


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
    if sim == "kinematic":
        return None
    cycles = dt / 0.001
    if sim == "franka" and not (round(cycles) >= 1 and math.isclose(cycles, round(cycles))):
        return (
            f"--sim franka runs a Panda's 1 kHz cycles: it needs a --dt of whole 1 ms cycles, "
            f"got {dt:g} s"
        )
    needed = {"solver": ("qp", solver), "limits": ("panda", limits)}
    wrong = {flag: pair for flag, pair in needed.items() if pair[0] != pair[1]}
    if wrong:  # only the flags that are wrong: a script without --solver is never told to pass it
        needs = " ".join(f"--{flag} {need}" for flag, (need, _) in wrong.items())
        got = " ".join(f"--{flag} {value}" for flag, (_, value) in wrong.items())
        return (
            f"--sim {sim} runs a Panda's servo, which takes only commands within the Panda's "
            f"limits: it needs {needs} (got {got})"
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


def add_sim_arguments(parser: argparse.ArgumentParser) -> None:
    """The world's own values and the setter's read-back (:func:`sim_options`)."""
    parser.add_argument(
        "--feedback", choices=FEEDBACKS,
        help="what the setter reads back each tick: chain-setpoint (the default in simulation: "
        "the measured q, the closed chain closed on the servos' setpoints q_d: a bounded "
        "squeeze), setpoint (q_d only; the default with --robot-ip, docs/real-robot.md) or "
        "measured (q only)",
    )  # fmt: skip
    parser.add_argument(
        "--world-restitution", type=float, metavar="E",
        help="the world's restitution, apart from the setter's model --restitution",
    )  # fmt: skip
    parser.add_argument(
        "--servo-stiffness-scale", type=float, default=1.0, metavar="S",
        help="mujoco: the servos' joint stiffness times S, unknown to the setter",
    )  # fmt: skip
    parser.add_argument(
        "--joint-armature", type=float, default=MENAGERIE_ARMATURE, metavar="KG_M2",
        help="mujoco: every arm joint's armature, unknown to the setter (Menagerie's Panda)",
    )  # fmt: skip
    parser.add_argument(
        "--joint-damping", type=float, default=MENAGERIE_DAMPING, metavar="NMS",
        help="mujoco: every arm joint's viscous damping (N.m.s/rad; Menagerie's Panda)",
    )  # fmt: skip
    reflex = parser.add_mutually_exclusive_group()
    reflex.add_argument(
        "--collision-thresholds", type=float, nargs=13, metavar="T",
        help="mujoco: the collision reflex's thresholds, 7 joint torques (N.m) then fx fy fz (N) "
        "tx ty tz (N.m) at the hand (default: libfranka's examples')",
    )  # fmt: skip
    reflex.add_argument("--no-reflex", action="store_true", help="mujoco: no collision reflex")


def sim_options(args: argparse.Namespace) -> SimOptions:
    """The :func:`add_sim_arguments` values (ScenarioError: one is out of range)."""
    thresholds = (
        None if args.no_reflex else
        CollisionThresholds() if args.collision_thresholds is None
        else CollisionThresholds.of(args.collision_thresholds)
    )  # fmt: skip
    return SimOptions(
        args.world_restitution, args.servo_stiffness_scale,
        JointDynamics(args.joint_armature, args.joint_damping), thresholds,
    )  # fmt: skip


def make_simulator(
    sim: str,
    robot: DualPanda,
    ball_world: BallWorld,
    dt: float,
    options: SimOptions | None = None,
) -> World | None:
    """The world of ``sim`` for the setter's ``ball_world``, with the world's own ``options``
    (its restitution, if given, replaces the setter's model in the world). None: the episode's
    default world (``kinematic`` with the setter's restitution)."""
    options = options or SimOptions()
    if options.restitution is not None:
        ball_world = dataclasses.replace(ball_world, restitution=options.restitution)
    if sim == "kinematic":
        if options.restitution is None:
            return None
        from experiments.setter.physics.world import KinematicWorld

        return KinematicWorld(robot, ball_world, dt)
    from .servo import ServoSettings
    from .world import MujocoWorld

    if sim == "mujoco":
        return MujocoWorld(robot, ball_world, dt, options=options)
    from experiments.franka.backend import ArmConfiguration
    from experiments.franka.lockstep_world import LockstepWorld
    from experiments.franka.panda import CYCLE, FRANKA_STIFFNESS
    from experiments.franka.sim_arms import SimulatedPair

    if options.thresholds is None:  # a Panda always has a reflex: the arms are given one
        options = dataclasses.replace(options, thresholds=CollisionThresholds())
    thresholds = options.thresholds or CollisionThresholds()
    unfiltered = ServoSettings(cutoff=None)  # the arm cycle applies libfranka's low-pass
    arms = SimulatedPair(MujocoWorld(robot, ball_world, CYCLE, unfiltered, options=options))
    configuration = ArmConfiguration(thresholds.joint, thresholds.cartesian, FRANKA_STIFFNESS)
    return LockstepWorld(arms, dt, configuration)


def _quantiles(values: NDArray[np.float64]) -> dict[str, float | None]:
    """Median, p95 and max of the finite ``values`` (None without any)."""
    return quantiles(values[np.isfinite(values)], ("median", "p95", "max"), None)


#: The keys of :func:`signal_summary`, in every episode summary (None where they do not apply).
SIGNAL_KEYS = (
    "torque_ratio_max", "torque_demand_ratio_max", "torque_saturated_ticks", "tracking_error",
    "weld_force", "weld_torque", "paddle_contact_steps", "other_contact_steps", "internal_force",
    "reflex_ratio_max", "late_cycles", "cycle_period_max", "contact_duration", "contact_depth",
    "physics_steps", "extra_physics_steps", "extra_physics_steps_per_impact",
    "coarse_contact_steps",
)  # fmt: skip
#: The world options (:meth:`SimOptions.as_dict`'s keys) that apply in each world: the kinematic
#: world has only its own restitution; MuJoCo and the simulated pair (``franka``) all of them.
WORLD_OPTIONS = {
    "kinematic": ("restitution",),
    "mujoco": ("restitution", "stiffness_scale", "joints", "collision_thresholds"),
    "franka": ("restitution", "stiffness_scale", "joints", "collision_thresholds"),
}


def world_options(sim: str, options: SimOptions) -> dict[str, Any]:
    """The world options of ``sim`` that apply to it (:data:`WORLD_OPTIONS`), as the world runs
    them: the simulated pair always has a reflex (the driver sets libfranka's default
    thresholds when none are given)."""
    if sim == "franka" and options.thresholds is None:
        options = dataclasses.replace(options, thresholds=CollisionThresholds())
    given = options.as_dict()
    return {key: given[key] for key in WORLD_OPTIONS[sim]}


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
    with the ball on the paddle / on anything else; ``internal_force``: the weld force's level
    and growth (:func:`~experiments.mujoco.squeeze.internal_force_summary`);
    ``reflex_ratio_max``: the largest external torque or hand wrench component over its
    collision threshold at any servo period's end (None without a reflex monitor). Through the
    Franka driver (``cycle_period`` logged; else None): ``late_cycles``, the cycles whose ``Duration``
    exceeded one 1 ms cycle (a lost cycle), and ``cycle_period_max`` (s); ``contact_duration`` (s) and
    ``contact_depth`` (m, the ball's penetration) of the paddle impacts: median, p95, max;
    ``physics_steps``, the physics steps taken, ``extra_physics_steps`` those beyond one per
    servo period (the finer steps around the ball's contacts) and
    ``extra_physics_steps_per_impact``; ``coarse_contact_steps``, normal-size physics steps
    with the ball touching something (0: every contact was resolved finely).

    Every key of :data:`SIGNAL_KEYS` is always there: all None in a kinematic run (no physics).
    """
    if "torque_ratio" not in arrays:
        return dict.fromkeys(SIGNAL_KEYS)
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
        "internal_force": internal_force_summary(
            arrays["t"], np.linalg.norm(arrays["weld_force"], axis=1)
        ),
        "reflex_ratio_max": _largest(arrays.get("reflex_ratio")),
        **_cycle_summary(arrays.get("cycle_period")),
        **_contact_statistics(arrays, impacts),
    }


def _cycle_summary(periods: NDArray[np.float64] | None) -> dict[str, Any]:
    """``late_cycles`` and ``cycle_period_max`` of the logged cycle periods (s); None without
    (no Franka driver)."""
    if periods is None:
        return {"late_cycles": None, "cycle_period_max": None}
    finite = periods[np.isfinite(periods)]
    return {
        "late_cycles": int(np.sum(finite > 1.5e-3)),
        "cycle_period_max": float(finite.max()) if finite.size else None,
    }


def _largest(values: NDArray[np.float64] | None) -> float | None:
    """The largest finite value (None: none)."""
    if values is None or not np.any(np.isfinite(values)):
        return None
    return float(np.nanmax(values))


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
    return np.array([float(impact[key]) for impact in impacts if impact.get(key) is not None])


def signal_rows(summary: dict[str, Any]) -> list[tuple[str, str]]:
    """Lines of the printed summary for the MuJoCo statistics (none for a kinematic run)."""
    if summary.get("torque_ratio_max") is None:
        return []

    def spread(name: str, scale: float = 1.0) -> str:
        q = summary[name]
        if q["median"] is None:
            return "n/a"
        return " / ".join(f"{scale * q[key]:.4g}" for key in ("median", "p95", "max"))

    force = summary["internal_force"]
    return [
        ("max |torque| / tau_max (before clamp)",
         f"{summary['torque_ratio_max']:.4g} ({summary['torque_demand_ratio_max']:.4g}, "
         f"{summary['torque_saturated_ticks']} ticks saturated)"),
        ("tracking error median / p95 / max (mrad)", spread("tracking_error", 1e3)),
        ("weld force median / p95 / max (N)", spread("weld_force")),
        ("weld torque median / p95 / max (N.m)", spread("weld_torque")),
        ("ball contact steps: paddle, other",
         f"{summary['paddle_contact_steps']}, {summary['other_contact_steps']}"),
        ("internal force p50 / p99 (N); p95 slope per 10 s window (N/min)",
         f"{_text(force['p50'])} / {_text(force['p99'])}; {_text(force['slope_10s'])}"),
        ("largest |external torque, wrench| / threshold", _text(summary["reflex_ratio_max"])),
        ("reflex", _reflex(summary.get("reflex"))),
        ("paddle contact median / p95 / max (ms)", spread("contact_duration", 1e3)),
        ("paddle contact depth median / p95 / max (mm)", spread("contact_depth", 1e3)),
        ("physics steps (extra; per impact)",
         f"{summary['physics_steps']} ({summary['extra_physics_steps']}; "
         f"{_per_impact(summary['extra_physics_steps_per_impact'])})"),
        ("normal-size steps in contact", summary["coarse_contact_steps"]),
    ]  # fmt: skip


def _text(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.4g}"


def _reflex(reflex: dict[str, Any] | None) -> str:
    if reflex is None:
        return "none"
    return (
        f"{reflex['arm']} {reflex['component']} at t = {reflex['time']:.4g} s: "
        f"{reflex['value']:.4g} (threshold {reflex['threshold']:.4g})"
    )


def _per_impact(value: float | None) -> str:
    return "n/a" if value is None else f"{value:.1f}"
