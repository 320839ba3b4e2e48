"""bench/coherence.py runs, checks that coherence leaves the rows unchanged, and prints its
figures (no timing is asserted)."""

from __future__ import annotations

from bench.coherence import main


def test_the_coherence_bench_runs_and_finds_the_same_rows(capsys):
    assert main(["--duration", "1", "--passes", "1"]) == 0
    out = capsys.readouterr().out
    assert "rows identical" in out and "rows' share on / off" in out
