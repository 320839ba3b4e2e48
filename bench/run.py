"""Benchmark of wbc's control tick: ``make bench`` or ``python bench/run.py [--ticks N]``.

Everything is measured side by side in one run (the methods take turns tick by tick, so they
see the same machine state), after a warm-up, and reported as median and 95th percentile:

* the full 4-level tick on the dual Panda (``config.update`` + ``Controller.compute_velocity``
  with ``solver="qp"``), split by phase: kinematics, task assembly, each level's solve;
* the report's null-space method (``solver="nullspace"``) on the same tick;
* pink (``pink.solve_ik`` with ``solver="proxqp"`` and pink's configuration/velocity limits) on
  the same robot, tasks and targets as one weighted QP, per call including its
  ``Configuration.update``;
* one small QP solve (a warm-started ProxQP solve of the tick's first level) as the unit of
  the "each extra level costs at most one small QP" target;
* scaling with the number of levels (1..6) and of joints (dual Panda, 14, vs Talos, 38).

Prints markdown tables and writes ``bench/results.md`` and ``bench/scaling.png``.
"""

from __future__ import annotations

import argparse
import gc
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:  # ``python bench/run.py`` from the project root
    sys.path.insert(0, str(HERE.parent))

from bench.scenario import (  # noqa: E402
    DT,
    Case,
    PinkSetup,
    WbcSetup,
    dual_panda_case,
    make_pink,
    make_wbc,
    talos_case,
)

TARGET_VS_PINK = 0.35
TARGET_VS_NULLSPACE = 1.0
TARGET_LEVEL_VS_SMALL_QP = 1.0
TARGET_REAL_TIME_FACTOR = 20.0
EPISODE_DURATION = 10.0  # simulated seconds of the report scenario

Sample = dict[str, Any]


# --- one tick of each method -------------------------------------------------------------------


def wbc_step(setup: WbcSetup) -> Sample:
    """Targets (untimed), then the timed tick: kinematics and compute_velocity."""
    setup.set_targets()
    start = time.perf_counter()
    setup.config.update(setup.q)
    updated = time.perf_counter()
    result = setup.controller.compute_velocity(setup.config, DT)
    done = time.perf_counter()
    setup.advance(result.q_dot)
    return {
        "tick": done - start,
        "kinematics": updated - start,
        "assembly": result.timings.assembly,
        "solve": result.timings.solve,
        "levels": result.timings.solve_per_level,
        "solved": result.solution.solved,
        "result": result,
    }


def pink_step(setup: PinkSetup) -> Sample:
    """Targets (untimed), then the timed ``Configuration.update`` + ``solve_ik``."""
    setup.set_targets()
    start = time.perf_counter()
    setup.configuration.update(setup.q)
    velocity = setup.solve(setup.configuration, setup.tasks, DT, solver="proxqp")
    done = time.perf_counter()
    setup.advance(velocity)
    return {"tick": done - start}


class SmallQP:
    """One warm-started ProxQP solve of a level-sized QP: the first level of the latest tick."""

    def __init__(self) -> None:
        from wbc.qp_backends import ProxQPBackend

        self._backend = ProxQPBackend()
        self._qp: Any = None

    def step(self, result: Any) -> Sample:
        A, b = result.jacobians[0], result.targets[0]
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


# --- statistics ---------------------------------------------------------------------------------


def stats(values: list[float]) -> tuple[float, float]:
    """(median, 95th percentile) in microseconds."""
    array = np.asarray(values) * 1e6
    return float(np.median(array)), float(np.percentile(array, 95))


def run_side_by_side(
    steps: dict[str, Callable[[], Sample]], ticks: int, warmup: int
) -> dict[str, list[Sample]]:
    """Call every step once per tick, in turn; keep the samples after ``warmup`` ticks."""
    samples: dict[str, list[Sample]] = {name: [] for name in steps}
    gc.collect()
    for tick in range(warmup + ticks):
        for name, step in steps.items():
            sample = step()
            if tick >= warmup:
                sample.pop("result", None)
                samples[name].append(sample)
    return samples


def column(samples: list[Sample], key: str) -> list[float]:
    return [sample[key] for sample in samples]


def fmt(value: float) -> str:
    return f"{value:.1f}"


# --- the measurements ---------------------------------------------------------------------------


def main_tick(panda: Case, ticks: int, warmup: int) -> tuple[dict[str, list[Sample]], list[str]]:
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
    )
    level_names = list(qp.controller.levels[i].name for i in range(len(qp.controller.levels)))
    return samples, level_names


def scaling_levels(panda: Case, ticks: int, warmup: int) -> dict[str, list[Sample]]:
    steps: dict[str, Callable[[], Sample]] = {}
    for levels in range(1, 7):
        for solver in ("qp", "nullspace"):
            setup = make_wbc(panda, solver, levels)
            steps[f"{solver}/{levels}"] = lambda setup=setup: wbc_step(setup)  # type: ignore[misc]
    return run_side_by_side(steps, ticks, warmup)


def scaling_joints(case: Case, ticks: int, warmup: int) -> dict[str, list[Sample]]:
    qp, nullspace, pink = make_wbc(case, "qp"), make_wbc(case, "nullspace"), make_pink(case)
    return run_side_by_side(
        {
            "qp": lambda: wbc_step(qp),
            "nullspace": lambda: wbc_step(nullspace),
            "pink": lambda: pink_step(pink),
        },
        ticks,
        warmup,
    )


def episode_real_time_factor(duration: float = EPISODE_DURATION) -> dict[str, float] | None:
    """The ball-setting episode's real-time factor (simulated seconds per wall second).

    ``run_episode(load_dual_panda(), make_throw("report"), SetterSettings(), BallWorld(),
    duration=...)`` with the viewer off; ``log.summary()["real_time_factor"]``. Also measured with
    ``record_conditions=False`` (the episode's per-tick condition-number SVDs skipped) and the
    median controller tick inside the episode, to show where the episode's wall time goes.
    Returns None (with a note) when ``experiments.setter`` is not importable.
    """
    try:
        from experiments.setter.ball import BallWorld
        from experiments.setter.episode import run_episode
        from experiments.setter.scenarios import make_throw
        from experiments.setter.setter import SetterSettings
        from robots.dual_panda import load_dual_panda
    except ImportError as error:
        print(f"episode real-time factor: skipped (experiments.setter: {error})")
        return None
    figures: dict[str, float] = {}
    for key, conditions in (("", True), ("_without_conditions", False)):
        log = run_episode(
            load_dual_panda(), make_throw("report"), SetterSettings(), BallWorld(),
            duration=duration, record_conditions=conditions,
        )  # fmt: skip
        summary = log.summary()
        figures[f"real_time_factor{key}"] = float(summary["real_time_factor"])  # type: ignore[arg-type]
        figures[f"tick_median{key}"] = float(summary["tick_time_median"]) * 1e6  # type: ignore[arg-type]
        figures[f"wall_per_tick{key}"] = log.wall_time / log.ticks * 1e6
    return figures


# --- report -------------------------------------------------------------------------------------


def machine_details() -> list[str]:
    import pinocchio
    import proxsuite

    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import pink

        pink_version = pink.__version__
    except ImportError:
        pink_version = "not installed"
    return [
        f"- CPU: {cpu}; {os.cpu_count()} logical cores; {platform.system()} {platform.release()}",
        f"- Python {platform.python_version()}, numpy {np.__version__}, "
        f"pinocchio {pinocchio.__version__}, proxsuite {proxsuite.__version__}, pink {pink_version}",
    ]


def table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def plot(levels: dict[str, list[Sample]], joints: dict[str, dict[str, list[Sample]]]) -> None:
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4))
    left, right = fig.subplots(1, 2)
    counts = list(range(1, 7))
    for solver, style in (("qp", "o-"), ("nullspace", "s--")):
        medians = [stats(column(levels[f"{solver}/{k}"], "tick"))[0] for k in counts]
        p95 = [stats(column(levels[f"{solver}/{k}"], "tick"))[1] for k in counts]
        left.plot(counts, medians, style, label=f"wbc {solver} (median)")
        left.fill_between(counts, medians, p95, alpha=0.2)
    left.set_xlabel("priority levels")
    left.set_ylabel("tick (us)")
    left.set_title("dual Panda: tick vs levels")
    left.legend()
    for method, style in (("qp", "o-"), ("nullspace", "s--"), ("pink", "^:")):
        nvs, medians = [], []
        for nv, samples in joints.items():
            nvs.append(int(nv))
            medians.append(stats(column(samples[method], "tick"))[0])
        right.plot(nvs, medians, style, label=method if method == "pink" else f"wbc {method}")
    right.set_xlabel("velocities nv (dual Panda 14, Talos 38)")
    right.set_ylabel("tick (us, median)")
    right.set_title("4 levels: tick vs joints")
    right.legend()
    fig.tight_layout()
    fig.savefig(HERE / "scaling.png", dpi=120)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=3000, help="measured ticks per figure")
    parser.add_argument("--warmup", type=int, default=300, help="ticks before measuring")
    parser.add_argument("--output", type=Path, default=HERE / "results.md")
    args = parser.parse_args(argv)
    ticks, warmup = args.ticks, args.warmup
    scale_ticks = max(200, ticks // 3)

    panda = dual_panda_case()
    main_samples, level_names = main_tick(panda, ticks, warmup)
    level_samples = scaling_levels(panda, scale_ticks, warmup)
    talos = talos_case()
    talos_samples = scaling_joints(talos, scale_ticks, warmup)
    episode = episode_real_time_factor()

    qp, ns, pink = main_samples["qp"], main_samples["nullspace"], main_samples["pink"]
    qp_tick, ns_tick, pink_tick = (stats(column(s, "tick")) for s in (qp, ns, pink))
    small_qp = stats(column(main_samples["small_qp"], "tick"))

    lines = ["# wbc control-tick benchmark", ""]
    lines += machine_details()
    lines += [
        f"- `python bench/run.py --ticks {ticks} --warmup {warmup}`: {ticks} measured ticks "
        f"(scaling: {scale_ticks}) after {warmup} warm-up ticks, dt = {DT} s, methods "
        "interleaved tick by tick; times in microseconds.",
        "",
        "## Full 4-level tick, dual Panda (14 joints)",
        "",
    ]
    rows = [["wbc qp: tick (kinematics + compute_velocity)", *map(fmt, qp_tick)]]
    for key in ("kinematics", "assembly", "solve"):
        rows.append([f"  qp {key}", *map(fmt, stats(column(qp, key)))])
    for index, name in enumerate(level_names):
        per_level = [sample["levels"][index] for sample in qp]
        rows.append([f"  qp solve level {index + 1} ({name})", *map(fmt, stats(per_level))])
    rows.append(["wbc nullspace (report's method): tick", *map(fmt, ns_tick)])
    for key in ("kinematics", "assembly", "solve"):
        rows.append([f"  nullspace {key}", *map(fmt, stats(column(ns, key)))])
    rows.append(["pink: Configuration.update + solve_ik (proxqp)", *map(fmt, pink_tick)])
    rows.append(["one small QP (warm ProxQP, level 1's size)", *map(fmt, small_qp)])
    lines += table(["figure", "median", "p95"], rows)
    unsolved = sum(not sample["solved"] for sample in qp)
    lines += ["", f"qp ticks not fully solved: {unsolved} of {len(qp)}.", ""]

    lines += ["## Scaling with the number of levels (dual Panda)", ""]
    rows = []
    previous = None
    increments = []
    for k in range(1, 7):
        qp_k = stats(column(level_samples[f"qp/{k}"], "tick"))
        ns_k = stats(column(level_samples[f"nullspace/{k}"], "tick"))
        increment = "" if previous is None else fmt(qp_k[0] - previous)
        if previous is not None:
            increments.append(qp_k[0] - previous)
        previous = qp_k[0]
        rows.append([str(k), *map(fmt, qp_k), increment, *map(fmt, ns_k)])
    lines += table(
        ["levels", "qp median", "qp p95", "qp added by this level", "nullspace median",
         "nullspace p95"],
        rows,
    )  # fmt: skip
    lines += [
        "",
        "1: all tasks in one level; 2: chain | rest; 3: chain | normal+position | posture; "
        "4: the report's; 5: chain split into position | rotation; 6: also position split "
        "into xy | z.",
        "",
        "## Scaling with the number of joints (4 levels)",
        "",
    ]
    joints = {str(panda.model.nv): main_samples, str(talos.model.nv): talos_samples}
    rows = []
    for case, samples in ((panda, main_samples), (talos, talos_samples)):
        q_k, n_k, p_k = (stats(column(samples[m], "tick")) for m in ("qp", "nullspace", "pink"))
        rows.append(
            [case.name, str(case.model.nv), *map(fmt, q_k), *map(fmt, n_k), *map(fmt, p_k),
             f"{q_k[0] / p_k[0]:.2f}"]
        )  # fmt: skip
    lines += table(
        ["robot", "nv", "qp median", "qp p95", "nullspace median", "nullspace p95",
         "pink median", "pink p95", "qp / pink"],
        rows,
    )  # fmt: skip

    worst_increment = max(increments)
    ratios = [
        ("full qp tick / pink solve_ik tick", qp_tick[0] / pink_tick[0], TARGET_VS_PINK),
        ("full qp tick / null-space tick", qp_tick[0] / ns_tick[0], TARGET_VS_NULLSPACE),
        ("largest per-level increment / one small QP", worst_increment / small_qp[0],
         TARGET_LEVEL_VS_SMALL_QP),
    ]  # fmt: skip
    lines += ["", "## Targets (ratios of medians, same run)", ""]
    rows = [[name, f"{value:.2f}", f"<= {target}", "yes" if value <= target else "no"]
            for name, value, target in ratios]  # fmt: skip
    if episode is not None:
        rtf = episode["real_time_factor"]
        rows.append(
            ["episode real-time factor (report scenario, 500 Hz, viewer off)", f"{rtf:.2f}",
             f">= {TARGET_REAL_TIME_FACTOR}", "yes" if rtf >= TARGET_REAL_TIME_FACTOR else "no"]
        )  # fmt: skip
    lines += table(["ratio", "value", "target", "met"], rows)
    if episode is not None:
        lines += [
            "",
            f"## Episode (report scenario, {EPISODE_DURATION} s simulated, viewer off)",
            "",
        ]
        lines += table(
            ["figure", "with condition numbers (default)", "record_conditions=False"],
            [
                ["real-time factor", f"{episode['real_time_factor']:.2f}",
                 f"{episode['real_time_factor_without_conditions']:.2f}"],
                ["wall time per tick (us)", fmt(episode["wall_per_tick"]),
                 fmt(episode["wall_per_tick_without_conditions"])],
                ["median setter tick incl. contact (us)", fmt(episode["tick_median"]),
                 fmt(episode["tick_median_without_conditions"])],
            ],
        )  # fmt: skip
    lines += ["", "![scaling](scaling.png)", ""]

    plot(level_samples, joints)
    text = "\n".join(lines)
    print(text)
    args.output.write_text(text)
    print(f"\nwrote {args.output} and {HERE / 'scaling.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
