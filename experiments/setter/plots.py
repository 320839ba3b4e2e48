"""Figures of an episode, as in the report: ball velocity (Figs. 2-3), condition numbers (4-5)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure  # no pyplot: no global backend, no display needed

from .episode import TASK_NAMES, EpisodeLog


def plot_ball_velocity(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """Ball velocity components over time, impacts marked (report Figs. 2-3)."""
    t = log.arrays["t"]
    velocity = log.arrays["ball_velocity"]
    figure = Figure(figsize=(8, 4))
    axis = figure.subplots()
    for column, label in enumerate(("v_x", "v_y", "v_z")):
        axis.plot(t, velocity[:, column], label=label)
    for impact in log.impacts:
        axis.axvline(float(impact["t"]), color="grey", linestyle=":", linewidth=0.8)
    axis.set_xlabel("time (s)")
    axis.set_ylabel("ball velocity (m/s)")
    axis.set_title(title or f"Ball velocity ({log.settings.ordering}, {log.settings.solver})")
    axis.legend()
    axis.grid(alpha=0.3)
    return _save(figure, path)


def plot_condition_numbers(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """Condition number of the stacked [J_p; J_s; J_t] and of each level over time (Figs. 4-5)."""
    t = log.arrays["t"]
    figure = Figure(figsize=(8, 4))
    axis = figure.subplots()
    axis.plot(t, log.arrays["condition_stacked"], label="stacked [J_p; J_s; J_t]", linewidth=2)
    for column, name in enumerate(TASK_NAMES):
        values = log.arrays["condition_tasks"][:, column]
        if np.all(np.isnan(values)) or name == "posture":
            continue
        axis.plot(t, values, label=name, alpha=0.7)
    axis.set_xlabel("time (s)")
    axis.set_ylabel("condition number")
    axis.set_yscale("log")
    posture = "on" if log.settings.posture else "off"
    axis.set_title(title or f"Condition numbers (posture {posture})")
    axis.legend()
    axis.grid(alpha=0.3, which="both")
    return _save(figure, path)


def _save(figure: Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    return path


def plot_velocity_grid(cases: list[dict], path: Path, columns: int = 2, title: str = "") -> Path:
    """Ball velocity components over time for several cases (one panel each; Figs. 2-3).

    Each case: ``{"title", "t", "ball_velocity" (n, 3), "impacts" (times)}``.
    """
    rows = (len(cases) + columns - 1) // columns
    figure = Figure(figsize=(6 * columns, 2.6 * rows))
    axes = figure.subplots(rows, columns, squeeze=False)
    for axis, case in zip(axes.flat, cases, strict=False):
        velocity = np.asarray(case["ball_velocity"])
        for column, label in enumerate(("v_x", "v_y", "v_z")):
            axis.plot(case["t"], velocity[:, column], label=label, linewidth=1)
        for t in case["impacts"]:
            axis.axvline(t, color="grey", linestyle=":", linewidth=0.8)
        axis.set_title(case["title"], fontsize=9)
        axis.set_xlabel("time (s)", fontsize=8)
        axis.set_ylabel("m/s", fontsize=8)
        axis.grid(alpha=0.3)
    for axis in list(axes.flat)[len(cases) :]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    if title:
        figure.suptitle(title)
    return _save(figure, path)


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
    figure = Figure(figsize=(12, 4))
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
    return _save(figure, path)
