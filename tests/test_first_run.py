"""wbc.first_run: one line logged when numba compiles one of wbc's functions, none otherwise."""

from __future__ import annotations

import logging

import numpy as np
from numba import njit
from numba.core import event

from wbc import first_run


def _compiled(module: str):
    """A fresh (uncached) numba function that claims to live in ``module``."""

    def double(x):
        return 2.0 * x

    double.__module__ = module
    return njit(cache=False)(double)


def _listening(notice: first_run.CompileNotice, *modules: str) -> list[str]:
    """Compile one function per module with ``notice`` registered; the lines it logged."""
    records: list[logging.LogRecord] = []

    class Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            records.append(record)

    handler = Collect()
    first_run.logger.addHandler(handler)
    event.register("numba:compile", notice)
    try:
        for module in modules:
            assert _compiled(module)(np.float64(1.5)) == 3.0
    finally:
        event.unregister("numba:compile", notice)
        first_run.logger.removeHandler(handler)
    return [r.getMessage() for r in records]


def test_a_compile_in_the_package_logs_the_notice_once():
    notice = first_run.CompileNotice(package="wbc_probe")
    lines = _listening(notice, "wbc_probe.solver", "wbc_probe", "wbc_probe.tasks.formulas")
    assert lines == [first_run.MESSAGE]
    assert notice.announced


def test_a_compile_outside_the_package_logs_nothing():
    notice = first_run.CompileNotice(package="wbc_probe")
    assert _listening(notice, "wbc_probex.other", "numpy.fake", "probe.wbc_probe") == []
    assert not notice.announced


def test_install_registers_a_notice_for_wbc():
    notice = first_run.install()
    try:
        _compiled("wbc.fake")(np.float64(1.0))
    finally:
        event.unregister("numba:compile", notice)
    assert notice.announced and notice.package == "wbc"
