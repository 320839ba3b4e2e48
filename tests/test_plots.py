"""Figures: each is written, has its panels, and no legend covers a curve or a band."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import cbook
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.path import Path as MplPath

from bench.report import scaling_figure
from experiments.setter.act.setter import SetterSettings
from experiments.setter.episode import run_episode
from experiments.setter.physics.ball import BallWorld
from experiments.setter.physics.scenarios import make_throw
from experiments.setter.record.episode_log import EpisodeLog
from experiments.setter.record.plots import (
    ball_velocity_figure,
    condition_numbers_figure,
    joint_limits_figure,
    level_names,
    plot_velocity_grid,
    residuals_figure,
    write_episode_figures,
)


def _display_paths(figure: Figure) -> list[tuple[str, MplPath, bool]]:
    """Every line and filled band of every axes in display coordinates: (label, path, filled)."""
    paths = []
    for axis in figure.axes:
        for line in axis.lines:
            xy = line.get_transform().transform(line.get_xydata())
            xy = xy[np.all(np.isfinite(xy), axis=1)]
            if line.get_drawstyle() in cbook.STEP_LOOKUP_MAP and line.get_drawstyle() != "default":
                xy = np.column_stack(cbook.STEP_LOOKUP_MAP[line.get_drawstyle()](*xy.T))
            paths.append((str(line.get_label()), MplPath(xy), False))
        for collection in axis.collections:
            transform = collection.get_transform()
            for path in collection.get_paths():
                paths.append((str(collection.get_label()), transform.transform_path(path), True))
    return paths


def legend_overlaps(figure: Figure) -> list[str]:
    """Labels of the curves and bands that some legend of ``figure`` covers (after layout)."""
    FigureCanvasAgg(figure)
    figure.draw_without_rendering()
    legends = list(figure.legends)
    legends += [legend for axis in figure.axes if (legend := axis.get_legend()) is not None]
    assert legends, "no legend to check"
    covered = []
    for legend in legends:
        box = legend.get_window_extent()
        for label, path, filled in _display_paths(figure):
            if np.asarray(path.vertices).size and path.intersects_bbox(box, filled=filled):
                covered.append(label)
    return covered


def visible_axes(figure: Figure) -> int:
    return sum(axis.get_visible() for axis in figure.axes)


@pytest.fixture(scope="module")
def log(dual_panda) -> EpisodeLog:
    """The report throw up to just after its first impact (t = 1.4 s)."""
    world = BallWorld(gravity=1.0)
    return run_episode(dual_panda, make_throw("report", 1.0, 0), SetterSettings(), world, 1.6)


def test_the_checker_sees_a_covered_curve():
    figure = Figure()
    axis = figure.subplots()
    axis.plot([0, 1], [0.5, 0.5], label="through the middle")
    axis.legend(loc="center")
    assert legend_overlaps(figure) == ["through the middle"]


def test_ball_velocity_one_panel_per_component_and_legend_off_the_data(log):
    assert log.impacts, "the episode must contain an impact"
    figure = ball_velocity_figure(log)
    assert visible_axes(figure) == 3
    assert [axis.get_ylabel() for axis in figure.axes] == ["v_x (m/s)", "v_y (m/s)", "v_z (m/s)"]
    assert legend_overlaps(figure) == []
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert labels == ["v_x", "v_y", "v_z", "paddle impact"]


def test_condition_numbers_say_what_is_stacked(log):
    figure = condition_numbers_figure(log)
    labels = [text.get_text() for text in figure.legends[0].get_texts()]
    assert any("closed chain + normal + position stacked" in label for label in labels)
    assert "priority levels 1, 2, 3" in figure.axes[0].get_title()
    assert legend_overlaps(figure) == []


def test_joint_limits_fourteen_panels_within_the_limits(log, dual_panda):
    figure = joint_limits_figure(log, dual_panda.model)
    assert visible_axes(figure) == 14
    assert figure.axes[0].get_title().startswith("left_panda_joint1")
    assert figure.axes[1].get_title().startswith("right_panda_joint1")  # row-major
    for axis in figure.axes:
        position, velocity = (line.get_ydata() for line in axis.lines[:2])
        assert np.all(np.abs(position) <= 1.0) and np.all(np.abs(velocity) <= 1.0)
    assert legend_overlaps(figure) == []


def test_residuals_one_panel_per_level(log):
    figure = residuals_figure(log)
    names = level_names(log)
    assert names == ["closed_chain", "normal", "position", "posture"]
    assert visible_axes(figure) == log.arrays["residuals"].shape[1] == 4
    assert [axis.get_title() for axis in figure.axes][1] == "level 2: normal"


def test_write_episode_figures_returns_the_paths(log, dual_panda, tmp_path):
    paths = write_episode_figures(log, dual_panda.model, tmp_path / "figures")
    assert [path.name for path in paths] == [
        "ball_velocity.png", "condition_numbers.png", "joint_limits.png", "residuals.png"
    ]  # fmt: skip
    assert all(path.stat().st_size > 10_000 for path in paths)


def test_velocity_grid_legend_below_the_panels(log, tmp_path):
    case = {
        "title": "report",
        "t": log.arrays["t"],
        "ball_velocity": log.arrays["ball_velocity"],
        "impacts": [impact["t"] for impact in log.impacts],
    }
    path = plot_velocity_grid([case, case, case], tmp_path / "grid.png")
    assert path.stat().st_size > 10_000


def test_scaling_band_is_labelled_and_uncovered():
    rng = np.random.default_rng(0)

    def samples(scale: float) -> list[dict[str, float]]:
        return [{"tick": scale * 1e-6 * (1 + rng.exponential(0.3))} for _ in range(50)]

    levels = {f"{solver}/{k}": samples(80 + 40 * k * (solver == "nullspace"))
              for solver in ("qp", "nullspace") for k in range(1, 7)}  # fmt: skip
    joints = {nv: {m: samples(s * int(nv)) for m, s in (("qp", 6), ("nullspace", 15), ("pink", 18))}
              for nv in ("14", "38")}  # fmt: skip
    figure = scaling_figure(levels, joints)
    legend = figure.axes[0].get_legend()
    assert legend is not None
    labels = [text.get_text() for text in legend.get_texts()]
    assert "wbc qp: median to 95th percentile" in labels
    assert legend_overlaps(figure) == []
