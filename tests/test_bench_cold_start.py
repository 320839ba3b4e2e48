"""bench/cold_start.py: its child reports every compiled function with its signatures and its
phases, and the text report shows them (a tiny run: one small kernel; no timing is checked)."""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.core import event

from bench.cold_start import COLUMNS, CompileRecorder, format_report, run


def test_tiny_run_reports_the_kernel_as_an_entry_with_one_signature() -> None:
    report = run("tiny")
    assert report["stack"] == "tiny"
    assert set(report["phases"]) == {"import", "build", "first tick"}
    assert report["cpu"] > 0.0 and report["wall"] > 0.0
    by_name = {f["name"]: f for f in report["functions"]}
    times = by_name["wbc.solver.products.times"]
    assert times["entry"] is True
    assert times["signatures"] == ["array(float64, 2d, C), array(float64, 2d, C)"]
    assert set(times["seconds"]) == set(COLUMNS)
    callees = [f for f in report["functions"] if f["name"] != "wbc.solver.products.times"]
    assert not any(f["entry"] for f in callees), "np.zeros inside times is no entry"
    text = format_report(report)
    assert text.startswith("stack tiny: ")
    assert "* wbc.solver.products.times" in text


def test_recorder_charges_a_callee_to_itself_and_counts_each_signature() -> None:
    @njit
    def inner(x):  # type: ignore[no-untyped-def]
        return x + 1

    @njit
    def outer(x):  # type: ignore[no-untyped-def]
        return inner(x) * 2

    recorder = CompileRecorder()
    kinds = ("numba:compile", "numba:run_pass", "numba:llvm_lock")
    for kind in kinds:
        event.register(kind, recorder)
    try:
        outer(np.float64(1.0))
        outer(np.int64(1))
    finally:
        for kind in kinds:
            event.unregister(kind, recorder)
    names = {name.rsplit(".", 1)[-1]: f for name, f in recorder.functions.items()}
    assert names["outer"].signatures == ["float64", "int64"]
    assert names["inner"].signatures == ["float64", "int64"]
    assert names["outer"].entry and not names["inner"].entry
    assert names["inner"].seconds["typing"] > 0.0  # its own typing, not charged to outer
