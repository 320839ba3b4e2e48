"""Benchmark of wbc's control tick: ``make bench`` or ``python bench/run.py [--ticks N]``.

Everything is measured side by side in one run (the methods take turns in blocks of ``--block``
ticks, so they see the same machine state; and once more alternating tick by tick, for the
cold-cache figure), after a warm-up, and reported as median and 95th percentile:

* the full 4-level tick on the dual Panda (``config.update`` + ``Controller.compute_velocity``
  with ``solver="qp"``), split by phase: kinematics, task assembly, each level's solve;
* the report's null-space method (``solver="nullspace"``) on the same tick;
* pink (``pink.solve_ik`` with ``solver="proxqp"`` and pink's configuration/velocity limits) on
  the same robot, tasks and targets as one weighted QP, per call including its
  ``Configuration.update``;
* one small QP solve (a warm-started ProxQP solve of the tick's first level) as the unit of
  the "each extra level costs at most one small QP" target;
* scaling with the number of levels (1..6) and of joints (dual Panda, 14, vs Talos, 38).

Prints markdown tables and writes ``--output`` (default ``out/bench/results.md``, untracked) and
``scaling.png`` beside it; ``make bench-commit`` writes the committed ``bench/results.md`` and
``bench/scaling.png``.
"""

from __future__ import annotations

import gc
import importlib.util
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:  # ``python bench/run.py`` from the project root
    sys.path.insert(0, str(HERE.parent))

from bench.per_level import per_level_medians  # noqa: E402
from bench.report import Measurements, markdown, plot  # noqa: E402
from bench.scenario import (  # noqa: E402
    DT,
    Case,
    PinkSetup,
    WbcSetup,
    dual_panda_case,
    make_pink,
    make_wbc,
    talos_case,
    timed_pink_tick,
    timed_wbc_tick,
)
from experiments.cli import OneLineParser, check_outputs  # noqa: E402

TARGET_VS_PINK = 0.35
TARGET_VS_NULLSPACE = 1.0
TARGET_LEVEL_VS_SMALL_QP = 1.0
TARGET_REAL_TIME_FACTOR = 20.0
EPISODE_DURATION = 10.0  # simulated seconds of the report scenario
EPISODE_REPEATS = 3  # episodes per real-time-factor figure (their median)
#: What the benchmark imports beyond the library: the peers (the ``bench`` extra) and the
#: demo's robots and figure (the ``experiments`` extra, which ``bench`` includes).
PEERS = ("pink", "embodik", "daqp", "example_robot_data", "matplotlib")
#: Default output: untracked (``out/`` is gitignored); ``make bench-commit`` writes ``bench/``.
OUTPUT = Path("out") / "bench" / "results.md"
ROUNDS = 5  # the measured ticks' parts over which same-run ratios are also shown

Sample = dict[str, Any]


# --- one tick of each method -------------------------------------------------------------------


def wbc_step(setup: WbcSetup) -> Sample:
    """Targets (untimed), then the timed tick: kinematics and compute_velocity."""
    tick, kinematics, result = timed_wbc_tick(setup)
    return {
        "tick": tick,
        "kinematics": kinematics,
        "assembly": result.timings.assembly,
        "solve": result.timings.solve,
        "levels": result.timings.solve_per_level,
        "solved": result.solution.solved,
        "result": result,
    }


def pink_step(setup: PinkSetup) -> Sample:
    """Targets (untimed), then the timed ``Configuration.update`` + ``solve_ik``."""
    return {"tick": timed_pink_tick(setup)}


class SmallQP:
    """One warm-started ProxQP solve of a level-sized QP: the first level of the latest tick."""

    def __init__(self) -> None:
        from wbc.solver.backends import ProxQPBackend

        self._backend = ProxQPBackend()
        self._qp: Any = None

    def step(self, result: Any) -> Sample:
        A, b = result.jacobians[0], result.desired_velocities[0]
        n = A.shape[1]
        H = A.T @ A + 1e-9 * np.trace(A.T @ A) * np.eye(n)
        g = -A.T @ b
        lower, upper = result.bounds.lower, result.bounds.upper
        if self._qp is None:
            self._qp = self._backend._new_qp(n, n, self._backend.eps_abs)
            self._qp.init(H, g, None, None, np.eye(n), lower, upper)
        start = time.perf_counter()
        self._qp.update(H, g, None, None, None, lower, upper)
        self._qp.solve()
        return {"tick": time.perf_counter() - start}


# --- side by side --------------------------------------------------------------------------------


def run_side_by_side(
    steps: dict[str, Callable[[], Sample]],
    ticks: int,
    warmup: int,
    block: int = 1,
    rounds: int = ROUNDS,
) -> dict[str, list[Sample]]:
    """Every step ``warmup + ticks`` times, the steps taking turns ``block`` ticks at a time.

    ``block=1`` alternates tick by tick (each tick runs right after the others' code: cold
    caches); a larger block lets each method run as in its own control loop, while load drift
    on the machine still hits all methods alike. Samples of the first ``warmup`` ticks of each
    step are dropped; the others carry ``"round"``: which of ``rounds`` consecutive, equal
    parts of the run they belong to (for the spread of same-run ratios over time).
    """
    if ticks < 1 or warmup < 0 or block < 1:
        raise ValueError(
            f"need ticks >= 1, warmup >= 0, block >= 1; got {ticks}, {warmup}, {block}"
        )
    samples: dict[str, list[Sample]] = {name: [] for name in steps}
    done = 0
    gc.collect()
    while done < warmup + ticks:
        count = min(block, warmup + ticks - done)
        for name, step in steps.items():
            for tick in range(done, done + count):
                sample = step()
                if tick >= warmup:
                    sample.pop("result", None)
                    sample["round"] = (tick - warmup) * rounds // ticks
                    samples[name].append(sample)
        done += count
    return samples


# --- the measurements ---------------------------------------------------------------------------


def main_tick(
    panda: Case, ticks: int, warmup: int, block: int
) -> tuple[dict[str, list[Sample]], list[str]]:
    qp, nullspace, pink = make_wbc(panda, "qp"), make_wbc(panda, "nullspace"), make_pink(panda)
    small = SmallQP()
    last: dict[str, Any] = {}

    def qp_step() -> Sample:
        sample = wbc_step(qp)
        last["result"] = sample["result"]
        return sample

    samples = run_side_by_side(
        {
            "qp": qp_step,
            "nullspace": lambda: wbc_step(nullspace),
            "pink": lambda: pink_step(pink),
            "small_qp": lambda: small.step(last["result"]),
        },
        ticks,
        warmup,
        block,
    )
    level_names = list(qp.controller.levels[i].name for i in range(len(qp.controller.levels)))
    return samples, level_names


def scaling_levels(panda: Case, ticks: int, warmup: int, block: int) -> dict[str, list[Sample]]:
    steps: dict[str, Callable[[], Sample]] = {}
    for levels in range(1, 7):
        for solver in ("qp", "nullspace"):
            setup = make_wbc(panda, solver, levels)
            steps[f"{solver}/{levels}"] = lambda setup=setup: wbc_step(setup)  # type: ignore[misc]
    return run_side_by_side(steps, ticks, warmup, block)


def three_methods(case: Case, ticks: int, warmup: int, block: int) -> dict[str, list[Sample]]:
    """wbc qp, wbc nullspace and pink on ``case`` (the joint scaling; with ``block=1`` the
    cold-cache figure)."""
    qp, nullspace, pink = make_wbc(case, "qp"), make_wbc(case, "nullspace"), make_pink(case)
    return run_side_by_side(
        {
            "qp": lambda: wbc_step(qp),
            "nullspace": lambda: wbc_step(nullspace),
            "pink": lambda: pink_step(pink),
        },
        ticks,
        warmup,
        block,
    )


def episode_real_time_factor(
    duration: float = EPISODE_DURATION, repeats: int = EPISODE_REPEATS
) -> dict[str, float] | None:
    """The ball-setting episode's real-time factor (simulated seconds per wall second).

    Each figure is the median over ``repeats`` episodes, the two variants alternating.

    ``run_episode(load_dual_panda(), make_throw("report"), SetterSettings(), BallWorld(),
    duration=...)`` with the viewer off; ``log.summary()["real_time_factor"]``. Also measured with
    ``record_conditions=False`` (the episode's per-tick condition-number SVDs skipped) and the
    median controller tick inside the episode, to show where the episode's wall time goes.
    Returns None (with a note) when ``experiments.setter`` is not importable.
    """
    try:
        from experiments.setter.act.setter import SetterSettings
        from experiments.setter.episode import run_episode
        from experiments.setter.physics.ball import BallWorld
        from experiments.setter.physics.scenarios import make_throw
        from robots.dual_panda import load_dual_panda
    except ImportError as error:
        print(f"episode real-time factor: skipped (experiments.setter: {error})")
        return None
    runs: dict[str, list[float]] = {}
    robot = load_dual_panda()
    for _ in range(repeats):
        for key, conditions in (("", True), ("_without_conditions", False)):
            log = run_episode(
                robot, make_throw("report"), SetterSettings(), BallWorld(),
                duration=duration, record_conditions=conditions,
            )  # fmt: skip
            summary = log.summary()
            figures = {
                f"real_time_factor{key}": float(summary["real_time_factor"]),  # type: ignore[arg-type]
                f"tick_median{key}": float(summary["tick_time_median"]) * 1e6,  # type: ignore[arg-type]
                f"wall_per_tick{key}": log.wall_time / log.ticks * 1e6,
            }
            for name, value in figures.items():
                runs.setdefault(name, []).append(value)
    return {name: float(np.median(values)) for name, values in runs.items()}


def require_peers(parser: OneLineParser, modules: tuple[str, ...] = PEERS) -> None:
    """Exit with status 2 and one line naming the ``bench`` extra if one of ``modules`` is
    missing (before anything is measured)."""
    missing = [name for name in modules if importlib.util.find_spec(name) is None]
    if missing:
        parser.error(
            f"the benchmark needs {', '.join(missing)}, not installed: "
            "pip install '.[bench]' (make bench installs it)"
        )


def main(argv: list[str] | None = None) -> int:
    """Entry point: measure, print the tables, write ``--output`` and ``scaling.png`` beside it."""
    parser = OneLineParser(
        prog="python bench/run.py",
        description="Benchmark of wbc's control tick against its peers; writes the tables to "
        "--output and the scaling figure beside it (scaling.png).",
    )
    parser.add_argument("--ticks", type=int, default=5000, help="measured ticks per figure")
    parser.add_argument("--warmup", type=int, default=300, help="ticks before measuring")
    parser.add_argument(
        "--block", type=int, default=50, help="ticks each method runs before the next takes over"
    )
    parser.add_argument(
        "--output", type=Path, default=OUTPUT,
        help="the markdown tables (make bench-commit: bench/results.md, the committed copy)",
    )  # fmt: skip
    parser.add_argument(
        "--quick", action="store_true",
        help="a short run to check the bench (300 ticks, 1 episode of 3 s, short bounded runs)",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.quick:
        args.ticks, args.warmup = 300, 50
    if args.ticks < 1 or args.warmup < 0 or args.block < 1:
        parser.error("--ticks and --block must be >= 1 and --warmup >= 0")
    figure = args.output.with_name("scaling.png")
    check_outputs(parser, files=[("--output", args.output), ("--output", figure)])
    require_peers(parser)
    ticks, warmup, block = args.ticks, args.warmup, args.block
    scale_ticks = ticks

    panda = dual_panda_case()
    main_samples, level_names = main_tick(panda, ticks, warmup, block)
    cold_samples = three_methods(panda, max(200, ticks // 2), warmup, block=1)
    level_samples = scaling_levels(panda, scale_ticks, warmup, block)
    talos = talos_case()
    talos_samples = three_methods(talos, scale_ticks, warmup, block)
    measurements = Measurements(
        command=f"python bench/run.py --ticks {ticks} --warmup {warmup} --block {block}",
        ticks=ticks, scale_ticks=scale_ticks, warmup=warmup, block=block, dt=DT,
        main=main_samples, level_names=level_names, cold=cold_samples, levels=level_samples,
        joints=[(panda.name, panda.model.nv, main_samples),
                (talos.name, talos.model.nv, talos_samples)],
        episode=episode_real_time_factor(*((3.0, 1) if args.quick else ())),
        per_level=per_level_medians(),
    )  # fmt: skip
    targets = {
        "vs_pink": TARGET_VS_PINK,
        "vs_nullspace": TARGET_VS_NULLSPACE,
        "level_vs_small_qp": TARGET_LEVEL_VS_SMALL_QP,
        "real_time_factor": TARGET_REAL_TIME_FACTOR,
    }
    text = markdown(measurements, targets, EPISODE_DURATION, EPISODE_REPEATS)
    from bench.bounded import report as bounded_report
    from bench.collision import report as collision_report

    text += "\n\n" + bounded_report(args.quick) + "\n\n" + collision_report(args.quick)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    plot(level_samples, {str(nv): samples for _, nv, samples in measurements.joints},
         figure)  # fmt: skip
    print(text)
    args.output.write_text(text)
    print(f"\nwrote {args.output} and {figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
