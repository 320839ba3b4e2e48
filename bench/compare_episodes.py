"""Two episodes' JSON summaries compared key by key, timings aside.

``python -m bench.compare_episodes A.json B.json [--atol 1e-9]``

Walks both documents together; every leaf must be equal, or for numbers within ``--atol``
(round-off), except the wall-time keys (:data:`TIMING_KEYS`: they differ from run to run).
Prints one line per differing key and a summary; exits 0 when every key matched, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

#: Keys holding wall times (s) or rates of wall time: never compared.
TIMING_KEYS = frozenset(
    {
        "tick_time_median", "tick_time_p95", "control_time_median", "control_time_p95",
        "real_time_factor", "solve_time", "wall_time",
    }
)  # fmt: skip


def differences(first: Any, second: Any, atol: float, path: str = "") -> tuple[list[str], int]:
    """The keys where ``first`` and ``second`` differ (beyond ``atol`` for numbers), as
    ``path: first != second`` lines, and how many leaves differed by round-off only (0 <
    |difference| <= atol)."""
    if isinstance(first, dict) and isinstance(second, dict):
        lines: list[str] = []
        rounded = 0
        for key in sorted(set(first) | set(second)):
            if key in TIMING_KEYS:
                continue
            where = f"{path}/{key}"
            if key not in first or key not in second:
                lines.append(f"{where}: only in {'second' if key not in first else 'first'}")
                continue
            more, close = differences(first[key], second[key], atol, where)
            lines += more
            rounded += close
        return lines, rounded
    if isinstance(first, list) and isinstance(second, list):
        if len(first) != len(second):
            return [f"{path}: {len(first)} items != {len(second)}"], 0
        lines, rounded = [], 0
        for index, (a, b) in enumerate(zip(first, second, strict=True)):
            more, close = differences(a, b, atol, f"{path}[{index}]")
            lines += more
            rounded += close
        return lines, rounded
    numbers = (int, float)
    if (
        isinstance(first, numbers) and isinstance(second, numbers)
        and not isinstance(first, bool) and not isinstance(second, bool)
    ):  # fmt: skip
        if first == second or (math.isnan(first) and math.isnan(second)):
            return [], 0
        if abs(first - second) <= atol:
            return [], 1
        return [f"{path}: {first!r} != {second!r} (difference {first - second:.3g})"], 0
    return ([] if first == second else [f"{path}: {first!r} != {second!r}"]), 0


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("first", type=Path, help="an episode's JSON summary")
    parser.add_argument("second", type=Path, help="the other one")
    parser.add_argument("--atol", type=float, default=1e-9, help="round-off allowed (units)")
    args = parser.parse_args(argv)
    documents = []
    for path in (args.first, args.second):
        try:
            documents.append(json.loads(path.read_text()))
        except (OSError, ValueError) as error:
            print(f"compare_episodes: cannot read {path}: {error}", file=sys.stderr)
            return 2
    lines, rounded = differences(documents[0], documents[1], args.atol)
    for line in lines:
        print(line)
    verdict = "identical" if not lines and not rounded else "within round-off"
    if lines:
        verdict = f"{len(lines)} keys differ"
    print(f"{verdict} (timings aside; {rounded} numbers within {args.atol:g})")
    return 1 if lines else 0


if __name__ == "__main__":
    raise SystemExit(main())
