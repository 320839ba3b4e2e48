"""Figures of an episode, as in the report: ball velocity (Figs. 2-3), condition numbers (4-5),
joints against their limits and the per-level residuals; :func:`write_episode_figures` writes all.

Legends sit outside the axes (below them, or to the right): they never cover a curve.
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure  # no pyplot: no global backend, no display needed

from wbc.files import write_atomically

from .episode_log import TASK_NAMES, EpisodeLog

#: Ball velocity components: name and colour; v_x is drawn widest so v_y cannot hide it.
VELOCITY_COMPONENTS = (("v_x", "tab:blue", 2.6, "-"), ("v_y", "tab:orange", 1.4, "--"),
                       ("v_z", "tab:green", 1.2, "-"))  # fmt: skip
#: Words for the condition-number curves.
CONDITION_LABELS = {
    "closed_chain": "closed chain (level 1)",
    "normal": "paddle normal",
    "position": "paddle position",
}
#: Residuals below this are drawn at it (log axis).
RESIDUAL_FLOOR = 1e-30


def _legend_below(figure: Figure, axes: Sequence[Axes], columns: int = 4) -> None:
    """One figure legend under all the axes (constrained layout makes room for it)."""
    handles: dict[str, Any] = {}
    for axis in axes:
        for handle, label in zip(*axis.get_legend_handles_labels(), strict=True):
            handles.setdefault(label, handle)
    figure.legend(list(handles.values()), list(handles), loc="outside lower center",
                  ncols=min(columns, len(handles)), fontsize=8, frameon=False)  # fmt: skip


def _impacts(axis: Axes, times: Sequence[float], label: bool = True) -> None:
    for index, t in enumerate(times):
        axis.axvline(t, color="grey", linestyle=":", linewidth=0.8,
                     label="paddle impact" if label and index == 0 else None)  # fmt: skip


def ball_velocity_figure(log: EpisodeLog, title: str = "") -> Figure:
    """Ball velocity over time, one panel per component, impacts marked (report Figs. 2-3)."""
    t = log.arrays["t"]
    velocity = log.arrays["ball_velocity"]
    figure = Figure(figsize=(8, 6), layout="constrained")
    axes = figure.subplots(3, 1, sharex=True)
    for column, (axis, (name, colour, width, style)) in enumerate(
        zip(axes, VELOCITY_COMPONENTS, strict=True)
    ):
        axis.plot(t, velocity[:, column], color=colour, linewidth=width, linestyle=style,
                  label=name)  # fmt: skip
        _impacts(axis, [float(impact["t"]) for impact in log.impacts], label=column == 2)
        low, high = axis.get_ylim()  # at least +/- 0.1 m/s: round-off is not blown up to fill it
        middle = 0.5 * (low + high)
        axis.set_ylim(min(low, middle - 0.1), max(high, middle + 0.1))
        axis.set_ylabel(f"{name} (m/s)")
        axis.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    axes[0].set_title(title or f"Ball velocity ({log.settings.ordering}, {log.settings.solver})")
    _legend_below(figure, axes)
    return figure


def condition_numbers_figure(log: EpisodeLog, title: str = "") -> Figure:
    """Condition number of the three task Jacobians stacked and of each level alone (Figs. 4-5)."""
    t = log.arrays["t"]
    figure = Figure(figsize=(9, 4.5), layout="constrained")
    axis = figure.subplots()
    axis.plot(t, log.arrays["condition_stacked"], linewidth=2.5, color="k",
              label="closed chain + normal + position stacked, [J_p; J_s; J_t]")  # fmt: skip
    for column, name in enumerate(TASK_NAMES):
        values = log.arrays["condition_tasks"][:, column]
        if np.all(np.isnan(values)) or name == "posture":  # the posture's Jacobian: identity
            continue
        axis.plot(t, values, label=f"{CONDITION_LABELS.get(name, name)} alone", alpha=0.8)
    axis.set_xlabel("time (s)")
    axis.set_ylabel("condition number (s_max / s_min)")
    axis.set_yscale("log")
    posture = "on" if log.settings.posture else "off"
    axis.set_title(title or f"Condition numbers (posture {posture}); J_p, J_s, J_t: Jacobians "
                   "of priority levels 1, 2, 3", fontsize=10)  # fmt: skip
    axis.grid(alpha=0.3, which="both")
    _legend_below(figure, [axis], columns=2)
    return figure


def joint_limits_figure(log: EpisodeLog, model: Any, title: str = "") -> Figure:
    """Every joint's position and velocity over time, each scaled by its limits so that the
    limits are at -1 and +1 (one panel per joint: left arm left, right arm right).

    ``model`` is the Pinocchio model (``lowerPositionLimit``, ``upperPositionLimit``,
    ``velocityLimit``); the log's ``q`` and ``q_dot`` have one column per joint.
    """
    t, q, q_dot = log.arrays["t"], log.arrays["q"], log.arrays["q_dot"]
    lower = np.asarray(model.lowerPositionLimit, dtype=float)
    upper = np.asarray(model.upperPositionLimit, dtype=float)
    velocity_limit = np.asarray(model.velocityLimit, dtype=float)
    position = 2.0 * (q - lower) / (upper - lower) - 1.0
    velocity = q_dot / velocity_limit
    names = list(model.names)[1:] if len(model.names) == q.shape[1] + 1 else []
    columns = 2
    rows = (q.shape[1] + columns - 1) // columns
    figure = Figure(figsize=(10, 1.35 * rows + 1.2), layout="constrained")
    axes = figure.subplots(rows, columns, sharex=True, sharey=True, squeeze=False)
    for joint in range(q.shape[1]):
        axis = axes[joint % rows, joint // rows]  # column-major: one arm per column
        axis.plot(t, position[:, joint], color="tab:blue", label="position: -1 lower limit, "
                  "+1 upper limit")  # fmt: skip
        axis.plot(t, velocity[:, joint], color="tab:red", linewidth=0.8,
                  label="velocity / velocity limit")  # fmt: skip
        for bound in (-1.0, 1.0):
            axis.axhline(bound, color="k", linewidth=1.2, label="limit" if bound > 0 else None)
        name = names[joint] if names else f"joint {joint + 1}"
        usage = np.max(np.abs(position[:, joint])), np.max(np.abs(velocity[:, joint]))
        axis.set_title(f"{name}: max |position| {usage[0]:.2f}, |velocity| {usage[1]:.2f}",
                       fontsize=8)  # fmt: skip
        axis.set_ylim(-1.25, 1.25)
        axis.tick_params(labelsize=7)
        axis.grid(alpha=0.3)
    for axis in axes.flat[q.shape[1] :]:
        axis.set_visible(False)
    for axis in axes[-1]:
        axis.set_xlabel("time (s)", fontsize=8)
    figure.suptitle(title or "Joints against their limits (scaled: limits at -1 and +1)")
    _legend_below(figure, list(axes.flat), columns=3)
    return figure


def level_names(log: EpisodeLog) -> list[str]:
    """Names of the residuals' columns: the setter's stack (closed chain, the two paddle tasks
    in ``settings.ordering``, posture if on). The log does not record them: derived here."""
    middle = ["normal", "position"]
    if log.settings.ordering != "normal-first":
        middle.reverse()
    names = ["closed_chain", *middle] + (["posture"] if log.settings.posture else [])
    count = log.arrays["residuals"].shape[1]
    return names if len(names) == count else [f"level {k + 1}" for k in range(count)]


def residuals_figure(log: EpisodeLog, title: str = "") -> Figure:
    """Each priority level's residual ``||A_k q_dot - b_k||`` over time, one panel per level."""
    t, residuals = log.arrays["t"], log.arrays["residuals"]
    names = level_names(log)
    figure = Figure(figsize=(8, 1.7 * len(names) + 1.0), layout="constrained")
    axes = figure.subplots(len(names), 1, sharex=True, squeeze=False)[:, 0]
    clamped = int(np.sum(residuals < RESIDUAL_FLOOR))
    for level, (axis, name) in enumerate(zip(axes, names, strict=True)):
        axis.plot(t, np.maximum(residuals[:, level], RESIDUAL_FLOOR), linewidth=0.9,
                  color=f"C{level}")  # fmt: skip
        axis.set_yscale("log")
        axis.set_ylabel("residual", fontsize=8)
        axis.set_title(f"level {level + 1}: {name.replace('_', ' ')}", fontsize=9)
        axis.grid(alpha=0.3, which="both")
    note = (
        f"; {clamped} values below {RESIDUAL_FLOOR:g} shown at {RESIDUAL_FLOOR:g}"
        if clamped
        else ""
    )
    axes[-1].set_xlabel(f"time (s){note}")
    figure.suptitle(title or "Per-level residual ||A_k q_dot - b_k|| (task units: m/s, rad/s)")
    return figure


def save_figure(figure: Figure, path: Path, dpi: int = 110) -> Path:
    """Write ``figure`` to ``path`` (format from the suffix, PNG by default) atomically, folders
    created, never over a device or a FIFO (:func:`wbc.files.write_atomically`); returns ``path``."""
    buffer = io.BytesIO()
    figure.savefig(buffer, dpi=dpi, format=Path(path).suffix[1:] or "png")
    return write_atomically(path, buffer.getvalue())


def plot_ball_velocity(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """:func:`ball_velocity_figure`, saved to ``path``."""
    return save_figure(ball_velocity_figure(log, title), path)


def plot_condition_numbers(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """:func:`condition_numbers_figure`, saved to ``path``."""
    return save_figure(condition_numbers_figure(log, title), path)


def write_episode_figures(log: EpisodeLog, model: Any, folder: Path) -> list[Path]:
    """Every figure of one episode into ``folder``; returns the paths written."""
    return [
        plot_ball_velocity(log, folder / "ball_velocity.png"),
        plot_condition_numbers(log, folder / "condition_numbers.png"),
        save_figure(joint_limits_figure(log, model), folder / "joint_limits.png"),
        save_figure(residuals_figure(log), folder / "residuals.png"),
    ]


def plot_velocity_grid(cases: list[dict], path: Path, columns: int = 2, title: str = "") -> Path:
    """Ball velocity components over time for several cases (one panel each; Figs. 2-3).

    Each case: ``{"title", "t", "ball_velocity" (n, 3), "impacts" (times)}``. v_x is drawn
    widest and v_y dashed over it: both stay visible where they coincide.
    """
    rows = (len(cases) + columns - 1) // columns
    figure = Figure(figsize=(6 * columns, 2.6 * rows + 0.6), layout="constrained")
    axes = figure.subplots(rows, columns, squeeze=False)
    for axis, case in zip(axes.flat, cases, strict=False):
        velocity = np.asarray(case["ball_velocity"])
        for column, (name, colour, width, style) in enumerate(VELOCITY_COMPONENTS):
            axis.plot(case["t"], velocity[:, column], color=colour, linewidth=0.6 * width,
                      linestyle=style, label=name)  # fmt: skip
        _impacts(axis, case["impacts"])
        axis.set_title(case["title"], fontsize=9)
        axis.set_xlabel("time (s)", fontsize=8)
        axis.set_ylabel("m/s", fontsize=8)
        axis.grid(alpha=0.3)
    for axis in list(axes.flat)[len(cases) :]:
        axis.set_visible(False)
    _legend_below(figure, list(axes.flat))
    if title:
        figure.suptitle(title)
    return save_figure(figure, path)


def plot_pose(model, q: np.ndarray, paddle_center, paddle_normal, radius: float, path: Path,
              title: str = "") -> Path:  # fmt: skip
    """A still of one configuration: both arms as joint-to-joint polylines and the paddle disk,
    from the front, the side and above (the report's Figs. 6-7)."""
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    joints = np.array([data.oMi[i].translation for i in range(1, model.njoints)])
    tips = [
        data.oMf[model.getFrameId(name)].translation
        for name in ("left_panda_hand_tcp", "right_panda_hand_tcp")
        if model.existFrame(name)
    ]
    arms = [np.vstack([[0.0, -0.5, 1.0], joints[:7], tips[:1]]),
            np.vstack([[0.0, 0.5, 1.0], joints[7:14], tips[1:2]])]  # fmt: skip
    normal = np.asarray(paddle_normal) / np.linalg.norm(paddle_normal)
    helper = np.array([0.0, 0.0, 1.0]) if abs(normal[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(normal, helper)
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    angles = np.linspace(0, 2 * np.pi, 60)
    disk = np.asarray(paddle_center) + radius * (
        np.outer(np.cos(angles), u) + np.outer(np.sin(angles), v)
    )
    figure = Figure(figsize=(12, 4), layout="constrained")
    for index, (elevation, azimuth, name) in enumerate(
        ((0, 0, "front (from +x)"), (0, 90, "side (from +y)"), (90, -90, "top"))
    ):
        axis = figure.add_subplot(1, 3, index + 1, projection="3d")
        for arm, colour in zip(arms, ("tab:blue", "tab:green"), strict=True):
            axis.plot(*arm.T, "-o", color=colour, markersize=3)
        axis.plot(*disk.T, color="tab:orange")
        axis.view_init(elev=elevation, azim=azimuth)
        axis.set_box_aspect((1, 1, 1))
        axis.set_xlim(-0.5, 1.0)
        axis.set_ylim(-0.75, 0.75)
        axis.set_zlim(0.9, 2.4)
        axis.set_title(name, fontsize=9)
    if title:
        figure.suptitle(title)
    return save_figure(figure, path)
