"""The sweep module's shared statistics: quantiles, rates, run lengths, groups and tables."""

from __future__ import annotations

import math

import numpy as np
import pytest

from experiments.setter.stats import (
    bar,
    bar_line,
    groups,
    quantiles,
    rate,
    run_length,
    table,
    wilson_interval,
)


def test_quantiles_name_their_statistics_and_the_empty_value():
    values = np.arange(1.0, 101.0)
    got = quantiles(values, ("median", "p05", "p95", "min", "max"))
    assert got == pytest.approx(
        {"median": 50.5, "p05": 5.95, "p95": 95.05, "min": 1.0, "max": 100.0}
    )
    assert quantiles([], ("median", "max"), None) == {"median": None, "max": None}
    assert all(math.isnan(v) for v in quantiles([]).values())  # type: ignore[arg-type]


def test_rate_carries_the_wilson_interval():
    assert rate(95, 100) == {"count": 95, "rate": 0.95, "ci95": list(wilson_interval(95, 100))}
    assert math.isnan(rate(0, 0)["rate"])


IMPACTS = [{"t": 1.0, "set": True}, {"t": 2.0, "set": True}, {"t": 3.0, "set": False},
           {"t": 4.0, "set": True}]  # fmt: skip


@pytest.mark.parametrize(
    ("fall", "counts", "expected"),
    [(None, None, 4), (2.5, None, 2), (0.5, None, 4), (None, "set", 2), (1.5, "set", 1)],
)
def test_run_length_ends_at_the_fall_or_at_a_refused_impact(fall, counts, expected):
    t = np.linspace(0.0, 5.0, 501)
    height = np.full_like(t, 1.5)
    if fall is not None:
        height[t >= fall] = 0.5  # below the floor from then on (before the first impact: ignored)
        if fall < 1.0:
            height[t > 1.0] = 1.5
    rule = None if counts is None else (lambda impact: impact[counts])
    assert run_length(IMPACTS, t, height, 1.0, rule) == expected
    assert run_length([], t, height, 1.0) == 0


def test_groups_keep_the_first_seen_order_and_table_aligns_columns():
    rows = [{"level": "3mm", "n": 1}, {"level": "exact", "n": 2}, {"level": "3mm", "n": 3}]
    grouped = groups(rows, "level")
    assert list(grouped) == ["3mm", "exact"] and [r["n"] for r in grouped["3mm"]] == [1, 3]
    text = table("Caption.", [("a", "---"), ("b", "---:")], [["x", "1"], ["y", "2"]])
    assert text == "Caption.\n\n| a | b |\n| --- | ---: |\n| x | 1 |\n| y | 2 |\n"


@pytest.mark.parametrize(
    ("value", "bound", "at_most", "met"),
    [(5.0, 10.0, True, True), (10.0, 10.0, True, True), (10.5, 10.0, True, False),
     (19.0, 18.0, False, True), (17.0, 18.0, False, False), (None, 10.0, True, False)],
    ids=["below-upper", "at-upper", "over-upper", "over-lower", "below-lower", "unmeasured"],
)  # fmt: skip
def test_a_bar_is_met_on_its_side_of_the_bound_and_never_unmeasured(value, bound, at_most, met):
    entry = bar("the bar", value, bound, at_most)
    assert entry == {"what": "the bar", "value": value, "bound": bound, "at_most": at_most,
                     "met": met}  # fmt: skip
    line = bar_line(entry, "nominal: ")
    if value is None:
        assert line == "- nominal: the bar: n/a (not measured)"
    else:
        assert line == f"- nominal: the bar: {value:.4g} ({'met' if met else 'NOT met'})"
