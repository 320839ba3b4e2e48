"""The cold first tick: what numba's compilation costs a fresh install, per phase and function.

``python -m bench.cold_start [--stack reach|collision] [--json out/cold_start.json]`` runs, in a
fresh child process whose ``NUMBA_CACHE_DIR`` is an empty folder, the stack's import, its
construction and its first ``compute_velocity``, and prints:

* the child's CPU seconds (user + sys, from ``resource.getrusage(RUSAGE_CHILDREN)`` in this
  process) and its wall time;
* the CPU seconds of each phase inside the child: ``import`` (``import wbc`` and the example's
  modules), ``build`` (the controller's construction), ``first tick`` (the first
  ``compute_velocity``, where the control kernels compile);
* per compiled function: its signatures compiled, and the CPU seconds spent on it alone (its
  callees' own compilations subtracted), split into type inference, lowering (numba's IR to
  LLVM IR) and LLVM (optimisation and machine code, the time the LLVM lock is held), read from
  numba's compile events (:mod:`numba.core.event`).

Stacks: ``reach``, ``examples/panda_reach.py``'s single Panda (position > orientation > posture
under the Panda's ``MotionLimit``: the stack issue 37's bar is measured on); ``collision``, the
collision kernels compiled on their own (:func:`wbc.constraints.proximity.moved_pairs`,
``broad_phase`` and ``damper_rows`` called once on a small table of the setter's shapes), so
their cost can be judged before they join the compiled tick; ``tiny``, one small kernel (a
check of this report's format).

CPU seconds measured on a shared machine vary with the other load (caches, frequency); compare
runs taken together, and read bench/NOTES.md ("Step 27") for figures taken alone.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from numba.core import event

#: The phases of numba's pipeline the report splits a function's own compile time into (a
#: pass not listed here counts as ``other``; ``llvm`` is the time the LLVM lock is held).
PHASES = {
    "nopython_type_inference": "typing",
    "native_lowering": "lowering",
}
COLUMNS = ("typing", "lowering", "llvm", "other")


@dataclass
class FunctionCompile:
    """One compiled function's own compile cost (CPU seconds, its callees' subtracted)."""

    name: str
    signatures: list[str] = field(default_factory=list)
    #: Compiled for a call from Python (no compile open around it): an entry of the stack.
    entry: bool = False
    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(COLUMNS, 0.0))
    #: The own CPU seconds of each of numba's passes (by pass name; ``llvm`` apart).
    passes: dict[str, float] = field(default_factory=dict)

    @property
    def total(self) -> float:
        return sum(self.seconds.values())


class CompileRecorder(event.Listener):
    """A listener of numba's ``numba:compile``, ``numba:run_pass`` and ``numba:llvm_lock`` events
    that charges every CPU second to the innermost event open, by function and phase."""

    def __init__(self) -> None:
        self.functions: dict[str, FunctionCompile] = {}
        # The open events: [function, column, start CPU, CPU of nested events, pass name].
        self._stack: list[list[Any]] = []

    def _function(self) -> str:
        for frame in reversed(self._stack):
            if frame[0] is not None:
                return str(frame[0])
        return "(outside a compile)"

    def on_start(self, event: Any) -> None:
        data = event.data or {}
        name: str | None = None
        column = "other"
        title = ""
        if event.kind == "numba:compile":
            function = data["dispatcher"].py_func
            name = f"{function.__module__}.{function.__qualname__}"
            entry = self.functions.setdefault(name, FunctionCompile(name))
            entry.signatures.append(", ".join(str(a) for a in data["args"]))
            entry.entry = entry.entry or not any(f[0] is not None for f in self._stack)
        elif event.kind == "numba:run_pass":
            title = str(data.get("name", "")).split(" [")[0]
            column = PHASES.get(title, "other")
        elif event.kind == "numba:llvm_lock":
            column = "llvm"
        self._stack.append([name, column, time.process_time(), 0.0, title])

    def on_end(self, event: Any) -> None:
        name, column, start, nested, title = self._stack.pop()
        elapsed = time.process_time() - start
        own = elapsed - nested
        if self._stack:
            self._stack[-1][3] += elapsed
        charged = name if name is not None else self._function()
        entry = self.functions.setdefault(charged, FunctionCompile(charged))
        entry.seconds[column if name is None else "other"] += own
        if title:
            entry.passes[title] = entry.passes.get(title, 0.0) + own


def _reach_first_tick(phases: dict[str, float]) -> None:
    """Import, build and tick ``examples/panda_reach.py``'s stack, charging each phase's CPU."""
    start = time.process_time()
    import wbc  # noqa: F401
    from examples.panda_reach import DT, build_reach

    phases["import"] = time.process_time() - start
    start = time.process_time()
    config, *_, controller = build_reach()
    phases["build"] = time.process_time() - start
    start = time.process_time()
    controller.compute_velocity(config, DT)
    phases["first tick"] = time.process_time() - start


def _collision_kernels(phases: dict[str, float]) -> None:
    """Compile the collision kernels alone: each called once on small C-contiguous arrays of
    the types :class:`~wbc.constraints.CollisionAvoidance` gives them (4 geometries, 2 pairs, a
    7-joint arm)."""
    start = time.process_time()
    import numpy as np

    from wbc.constraints.proximity import broad_phase, damper_rows, moved_pairs

    phases["import"] = time.process_time() - start
    start = time.process_time()
    pairs, geometries, nq = 2, 4, 7
    placements = np.tile(np.r_[np.eye(3).ravel(order="F"), np.zeros(3)], (geometries, 1))
    placements[:, 9] = np.arange(geometries)
    first, second = np.array([0, 1]), np.array([2, 3])
    reach = np.full((pairs, 3), 10.0)
    slack = np.zeros(pairs)
    levers = np.ones((pairs, nq))
    support = np.ones((geometries, nq), np.bool_)
    results = np.zeros((pairs, 10))
    results[:, 0] = 0.1
    results[:, 4] = 0.1
    phases["build"] = time.process_time() - start
    start = time.process_time()
    live = moved_pairs(np.zeros(nq), np.zeros((pairs, nq)), levers, slack, 0.01)
    kept = broad_phase(placements, np.zeros((geometries, 3)), np.ones((geometries, 3)), first,
                       second, reach, live, slack)  # fmt: skip
    damper_rows(results, np.ones((6, nq)), support, first, second, kept, 1e-6)
    phases["first tick"] = time.process_time() - start


def _tiny(phases: dict[str, float]) -> None:
    """One small kernel (:func:`wbc.solver.products.times`) compiled for one call: a run of a
    second or two, for checking this bench's report."""
    start = time.process_time()
    import numpy as np

    from wbc.solver.products import times

    phases["import"] = time.process_time() - start
    phases["build"] = 0.0
    start = time.process_time()
    times(np.eye(2), np.ones((2, 3)))
    phases["first tick"] = time.process_time() - start


STACKS = {"reach": _reach_first_tick, "collision": _collision_kernels, "tiny": _tiny}


def child(stack: str, json_path: str) -> None:
    """The child's side: record the compile events while the stack runs; write the report."""
    recorder = CompileRecorder()
    for kind in ("numba:compile", "numba:run_pass", "numba:llvm_lock"):
        event.register(kind, recorder)
    phases: dict[str, float] = {}
    STACKS[stack](phases)
    report = {
        "phases": phases,
        "functions": [
            {
                "name": f.name,
                "entry": f.entry,
                "signatures": f.signatures,
                "seconds": f.seconds,
                "passes": dict(sorted(f.passes.items(), key=lambda item: -item[1])[:5]),
            }
            for f in sorted(recorder.functions.values(), key=lambda f: -f.total)
        ],
    }
    Path(json_path).write_text(json.dumps(report, indent=1))


def run(stack: str = "reach") -> dict[str, Any]:
    """Run ``stack``'s first tick in a fresh child with an empty ``NUMBA_CACHE_DIR``; return the
    child's report with its ``cpu`` (user + sys) and ``wall`` seconds added."""
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as scratch:
        report_path = os.path.join(scratch, "report.json")
        environment = dict(os.environ, NUMBA_CACHE_DIR=cache)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall = time.perf_counter()
        subprocess.run(
            [sys.executable, "-m", "bench.cold_start", "--child", stack, report_path],
            env=environment,
            check=True,
        )
        wall = time.perf_counter() - wall
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        report: dict[str, Any] = json.loads(Path(report_path).read_text())
    report["stack"] = stack
    report["cpu"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    report["wall"] = wall
    return report


def format_report(report: dict[str, Any], top: int = 25) -> str:
    """The report as text: totals, phases, then the ``top`` costliest functions."""
    lines = [
        f"stack {report['stack']}: {report['cpu']:.1f} s of CPU (user + sys), "
        f"{report['wall']:.1f} s wall, in a fresh process with an empty NUMBA_CACHE_DIR",
        "phases (CPU s): "
        + ", ".join(f"{name} {seconds:.1f}" for name, seconds in report["phases"].items()),
    ]
    functions = report["functions"]
    totals: dict[str, float] = defaultdict(float)
    for function in functions:
        for column, seconds in function["seconds"].items():
            totals[column] += seconds
    lines.append(
        f"compiling (CPU s): {sum(totals.values()):.1f} = "
        + " + ".join(f"{column} {totals[column]:.1f}" for column in COLUMNS)
    )
    lines.append(
        f"{'function (* compiled for a call from Python)':<58} {'sigs':>4} {'own s':>6} "
        + " ".join(f"{c:>8}" for c in COLUMNS)
    )
    for function in functions[:top]:
        seconds = function["seconds"]
        lines.append(
            f"{('* ' if function['entry'] else '') + function['name'][-56:]:<58} "
            f"{len(function['signatures']):>4} "
            f"{sum(seconds.values()):>6.2f} " + " ".join(f"{seconds[c]:>8.2f}" for c in COLUMNS)
        )
    if len(functions) > top:
        rest = sum(sum(f["seconds"].values()) for f in functions[top:])
        lines.append(f"... {len(functions) - top} more functions, {rest:.2f} s")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stack", choices=sorted(STACKS), default="reach")
    parser.add_argument("--json", help="also write the report to this file")
    parser.add_argument("--child", nargs=2, metavar=("STACK", "JSON"), help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        child(*args.child)
        return 0
    report = run(args.stack)
    print(format_report(report))
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(report, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
