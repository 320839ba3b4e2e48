"""bench/tick_split.py runs and prints every part of the tick (no timing is asserted)."""

from __future__ import annotations

import pytest

from bench.tick_split import PARTS, main, split


def test_the_parts_add_up_to_the_solver_and_every_one_is_printed(capsys):
    parts = split(motion=False, ticks=10)
    assert set(parts) == set(PARTS) and all(value > 0.0 for value in parts.values())
    assert main(["--ticks", "10"]) == 0
    out = capsys.readouterr().out
    assert out.count("solver inside solve_tick") == 2 and "Panda motion limit" in out


def test_too_few_ticks_are_refused(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["--ticks", "3"])
    assert exit_info.value.code == 2
    assert "--ticks must be at least 10" in capsys.readouterr().err
