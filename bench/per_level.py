"""Each level's own cost inside the compiled descent (``python bench/per_level.py``).

In a tick, the levels whose optimum is interior are solved in one compiled call and share its
time; this measures them one at a time instead: for a recorded tick of the 4-level stack,
:func:`wbc.solver.descent.descend_levels` runs level k alone (its ``row_starts`` cut after level k), from the
state the higher levels left, many times. Each figure includes one kernel call's dispatch
(its named-tuple arguments unbox slower than the tick's plain tuples), so their sum exceeds
the one-call descent.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:  # ``python bench/per_level.py`` from the project root
    sys.path.insert(0, str(HERE.parent))

from bench.scenario import DT, dual_panda_case, make_wbc  # noqa: E402
from wbc.solver.descent import descend_levels  # noqa: E402
from wbc.solver.level_rules import (  # noqa: E402
    Box,
    DescentOutputs,
    Held,
    Stack,
    make_tolerances,
    start_point,
)


def per_level_medians(ticks: int = 300, repeats: int = 2000) -> list[tuple[str, float]]:
    """(level name, median us of its own descent call) for the 4-level stack after ``ticks``."""
    setup = make_wbc(dual_panda_case(), "qp")
    for _ in range(ticks):
        setup.set_targets()
        setup.config.update(setup.q)
        result = setup.controller.compute_velocity(setup.config, DT)
        setup.q = setup.config.integrate(result.q_dot, DT)
        setup.t += DT
    A = np.ascontiguousarray(np.vstack(result.jacobians))
    b = np.concatenate(result.desired_velocities)
    rows = np.cumsum([0] + [J.shape[0] for J in result.jacobians]).astype(np.int64)
    low, high = result.bounds.lower, result.bounds.upper
    _, x, _, _ = start_point(low, high)
    n, p = x.shape[0], len(result.jacobians)
    basis, identity = np.eye(n), True
    box = Box(low, high)
    tolerances = make_tolerances(0.0)
    medians = []
    for level, name in enumerate(result.level_names):
        cut = rows[: level + 2]  # the stack ends after this level
        outputs = DescentOutputs(
            np.empty((p, n)), *(np.zeros(p, np.int64) for _ in range(3)), np.zeros(level + 1),
            np.zeros(p, np.int64), np.zeros((p, n), np.int8), np.zeros(level + 1),
            np.zeros((p, 0, 0)), np.zeros(p, np.int64),  # cold SVDs: no rotations kept
            np.zeros((n, n + 1)), np.zeros(1, np.int64),  # nothing carried (no band)
        )  # fmt: skip
        stack = Stack(A, b, cut, np.zeros((0, n)), np.zeros(0), np.zeros(level + 2, np.int64))
        held = Held(np.zeros((0, n)), np.zeros(0))

        def call(
            level=level,
            stack=stack,
            x=x,
            basis=basis,
            identity=identity,
            outputs=outputs,
            held=held,
        ):  # type: ignore[no-untyped-def]
            return descend_levels(
                stack, level, x, basis, identity, box, held, 0, tolerances, outputs
            )

        reached, x_next, basis_next, identity_next, _ = call()
        if reached != level + 1:
            raise RuntimeError(f"level {name} needs a QP at this tick: pick another tick")
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            call()
            times.append(time.perf_counter() - start)
        medians.append((name, float(np.median(times)) * 1e6))
        x, basis, identity = x_next, basis_next, identity_next
    return medians


if __name__ == "__main__":
    for level_name, median in per_level_medians():
        print(f"{level_name:>14}: {median:6.1f} us")
