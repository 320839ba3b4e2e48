"""Task-ordering and posture experiments at a small size; the edge throw and arm-split solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments import posture, task_ordering
from experiments.setter.act.setter import SetterSettings
from experiments.setter.errors import ScenarioError
from experiments.setter.physics.scenarios import make_throw


def test_edge_throw_and_unknown_solver():
    throw = make_throw("edge")
    assert throw.name == "edge" and throw.v0[0] == pytest.approx(-0.40)
    SetterSettings(solver="nullspace-arm-split")
    with pytest.raises(ScenarioError):
        SetterSettings(solver="nope")


def test_task_ordering_case_rows_and_table():
    results = [
        task_ordering.run_case(task_ordering.Case("report", solver, ordering, duration=1.6))
        for solver in ("qp", "nullspace-arm-split")
        for ordering in ("normal-first", "position-first")
    ]
    rows = [result["row"] for result in results]
    assert all(row["caught"] for row in rows)
    qp = rows[0]
    assert qp["xy_speed_after"] < 1e-3 and qp["position_error"] < 1e-3
    assert np.asarray(results[0]["ball_velocity"]).shape[1] == 3
    table = task_ordering.markdown_table(rows)
    assert "report, Table I" in table and "nullspace-arm-split" in table
    targets = task_ordering.check_targets(rows)
    assert targets == {}  # no singular rows here


def test_edge_throw_is_beyond_reach_and_normal_first_keeps_the_normal():
    rows = [
        task_ordering.run_case(task_ordering.Case("edge", "qp", ordering, duration=2.0))["row"]
        for ordering in ("normal-first", "position-first")
    ]
    normal_first, position_first = rows
    assert not normal_first["reachable"]  # beyond the probe's tolerance, attempted anyway
    assert normal_first["caught"] and position_first["caught"]
    assert normal_first["position_error"] > 0.02  # the position task gives way
    assert position_first["xy_speed_after"] > 10 * normal_first["xy_speed_after"]


def test_posture_case_and_table():
    results = [
        posture.run_case(posture.PostureCase("qp", on, duration=0.5)) for on in (True, False)
    ]
    for result in results:
        assert math.isfinite(result["condition_mean"]) and len(result["final_q"]) == 14
    table = posture.markdown_table(results)
    assert "report, Table II" in table and "| qp |" in table
