"""Figures of an episode, as in the report: ball velocity (Figs. 2-3), condition numbers (4-5)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; never needs a display
import matplotlib.pyplot as plt
import numpy as np

from .episode import TASK_NAMES, EpisodeLog


def plot_ball_velocity(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """Ball velocity components over time, impacts marked (report Figs. 2-3)."""
    t = log.arrays["t"]
    velocity = log.arrays["ball_velocity"]
    figure, axis = plt.subplots(figsize=(8, 4))
    for column, label in enumerate(("v_x", "v_y", "v_z")):
        axis.plot(t, velocity[:, column], label=label)
    for impact in log.impacts:
        axis.axvline(float(impact["t"]), color="grey", linestyle=":", linewidth=0.8)  # type: ignore[arg-type]
    axis.set_xlabel("time (s)")
    axis.set_ylabel("ball velocity (m/s)")
    axis.set_title(title or f"Ball velocity ({log.settings.ordering}, {log.settings.solver})")
    axis.legend()
    axis.grid(alpha=0.3)
    return _save(figure, path)


def plot_condition_numbers(log: EpisodeLog, path: Path, title: str = "") -> Path:
    """Condition number of the stacked [J_p; J_s; J_t] and of each level over time (Figs. 4-5)."""
    t = log.arrays["t"]
    figure, axis = plt.subplots(figsize=(8, 4))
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


def _save(figure: plt.Figure, path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path
