"""The statistics every study shares: :func:`wilson_interval` / :func:`rate` (a proportion and
its 95% interval), :func:`quantiles`, :func:`run_length` (consecutive impacts before the ball
falls), :func:`groups` (rows by a column), :func:`table` (a markdown table) and :func:`bar` (an
issue's bar with its value and whether it is met; :func:`bar_line` its line in a report)."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: Height of the table top (m): a ball below it after an impact has ended its run of bounces.
TABLE_TOP = 1.0


def wilson_interval(successes: int, trials: int, z: float = 1.959964) -> tuple[float, float]:
    """95% Wilson score interval of a binomial proportion (NaN when there are no trials)."""
    if trials == 0:
        return math.nan, math.nan
    p = successes / trials
    denominator = 1 + z * z / trials
    center = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    return max(0.0, center - half), min(1.0, center + half)


def rate(successes: int, trials: int) -> dict[str, Any]:
    """``count``, ``rate`` (NaN without trials) and its 95% Wilson interval ``ci95``."""
    return {
        "count": successes,
        "rate": successes / trials if trials else math.nan,
        "ci95": list(wilson_interval(successes, trials)),
    }


#: The statistics :func:`quantiles` knows, by name.
_STATISTICS: dict[str, Callable[[np.ndarray], float]] = {
    "median": lambda a: float(np.median(a)),
    "p05": lambda a: float(np.percentile(a, 5)),
    "p95": lambda a: float(np.percentile(a, 95)),
    "min": lambda a: float(np.min(a)),
    "max": lambda a: float(np.max(a)),
}


def quantiles(
    values: Sequence[float] | np.ndarray,
    names: Sequence[str] = ("median", "p95"),
    empty: float | None = math.nan,
) -> dict[str, float | None]:
    """The named statistics of ``values`` (any of median, p05, p95, min, max), each ``empty``
    when there are no values."""
    array = np.asarray(values, dtype=float)
    return {name: _STATISTICS[name](array) if array.size else empty for name in names}


def run_length(
    impacts: Sequence[dict[str, Any]],
    t: np.ndarray,
    height: np.ndarray,
    floor: float = TABLE_TOP,
    counts: Callable[[dict[str, Any]], bool] | None = None,
) -> int:
    """Consecutive impacts from the first one: those before the ball first falls below ``floor``
    (m) after the first impact, up to the first that ``counts`` refuses (e.g. a set without a
    plan). ``t`` (T,) and ``height`` (T,) are the logged times (s) and ball heights (m)."""
    if not impacts:
        return 0
    below = np.nonzero((t > float(impacts[0]["t"])) & (height < floor))[0]
    end = float(t[below[0]]) if below.size else math.inf
    length = 0
    for impact in impacts:
        if float(impact["t"]) >= end or (counts is not None and not counts(impact)):
            break
        length += 1
    return length


def groups(rows: Sequence[dict[str, Any]], column: str) -> dict[str, list[dict[str, Any]]]:
    """The rows by their value of ``column`` (as text), in the order first seen."""
    out: dict[str, list[dict[str, Any]]] = {}
    for row in rows:
        out.setdefault(str(row[column]), []).append(row)
    return out


def table(caption: str, header: Sequence[tuple[str, str]], lines: Sequence[Sequence[str]]) -> str:
    """A markdown table under ``caption``: ``header`` is (title, alignment) per column, the
    alignment ``---`` (left) or ``---:`` (right)."""
    out = [caption, "", "| " + " | ".join(title for title, _ in header) + " |"]
    out.append("| " + " | ".join(align for _, align in header) + " |")
    out.extend("| " + " | ".join(cells) + " |" for cells in lines)
    return "\n".join(out) + "\n"


def bar(what: str, value: float | None, bound: float, at_most: bool) -> dict[str, Any]:
    """A study's bar as its summary keeps it: ``what`` it says, the measured ``value`` (None:
    not measured, so not met) against ``bound``, an upper bound if ``at_most`` (else a lower
    one), and whether it is ``met``."""
    met = value is not None and (value <= bound if at_most else value >= bound)
    return {"what": what, "value": value, "bound": bound, "at_most": at_most, "met": met}


def bar_line(entry: dict[str, Any], prefix: str = "") -> str:
    """A :func:`bar` as a markdown list item: ``- PREFIXwhat: value (met | NOT met | not
    measured)``, the value to 4 significant digits."""
    value = entry["value"]
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return f"- {prefix}{entry['what']}: n/a (not measured)"
    verdict = "met" if entry["met"] else "NOT met"
    return f"- {prefix}{entry['what']}: {format(value, '.4g')} ({verdict})"
