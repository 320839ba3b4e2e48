"""Tables, plot and markdown of ``bench/run.py``: ``bench/results.md`` and ``bench/scaling.png``.

Every figure is a median or 95th percentile in microseconds of samples taken by
``bench.run``; ratios are of medians measured in the same run.
"""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

Sample = dict[str, Any]


def stats(values: list[float]) -> tuple[float, float]:
    """(median, 95th percentile) in microseconds."""
    array = np.asarray(values) * 1e6
    return float(np.median(array)), float(np.percentile(array, 95))


def column(samples: list[Sample], key: str) -> list[float]:
    return [sample[key] for sample in samples]


def fmt(value: float) -> str:
    return f"{value:.1f}"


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


def scaling_figure(
    levels: dict[str, list[Sample]], joints: dict[str, dict[str, list[Sample]]]
) -> Figure:
    """The tick against the number of levels (left) and of joints (right).

    Left, each solver's shaded band spans its median to its 95th percentile tick. Legends sit
    below the axes.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 4.8), layout="constrained")
    left, right = fig.subplots(1, 2)
    counts = list(range(1, 7))
    for solver, style, colour in (("qp", "o-", "C0"), ("nullspace", "s--", "C1")):
        medians = [stats(column(levels[f"{solver}/{k}"], "tick"))[0] for k in counts]
        p95 = [stats(column(levels[f"{solver}/{k}"], "tick"))[1] for k in counts]
        left.plot(counts, medians, style, color=colour, label=f"wbc {solver} (median)")
        left.fill_between(counts, medians, p95, alpha=0.2, color=colour,
                          label=f"wbc {solver}: median to 95th percentile")  # fmt: skip
    left.set_xlabel("priority levels")
    left.set_ylabel("tick (us)")
    left.set_title("dual Panda: tick vs levels")
    left.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncols=2, fontsize=8,
                frameon=False)  # fmt: skip
    for method, style in (("qp", "o-"), ("nullspace", "s--"), ("pink", "^:")):
        nvs, medians = [], []
        for nv, samples in joints.items():
            nvs.append(int(nv))
            medians.append(stats(column(samples[method], "tick"))[0])
        right.plot(nvs, medians, style, label=method if method == "pink" else f"wbc {method}")
    right.set_xlabel("velocities nv (dual Panda 14, Talos 38)")
    right.set_ylabel("tick (us, median)")
    right.set_title("4 levels: tick vs joints")
    right.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncols=3, fontsize=8,
                 frameon=False)  # fmt: skip
    return fig


def plot(
    levels: dict[str, list[Sample]], joints: dict[str, dict[str, list[Sample]]], path: Path
) -> None:
    """:func:`scaling_figure`, saved to ``path``."""
    scaling_figure(levels, joints).savefig(path, dpi=120)


@dataclass
class Measurements:
    """Everything ``bench/run.py`` measured, in one run (samples in seconds)."""

    command: str
    ticks: int
    scale_ticks: int
    warmup: int
    block: int
    dt: float
    main: dict[str, list[Sample]]  # "qp", "nullspace", "pink", "small_qp"
    level_names: list[str]
    cold: dict[str, list[Sample]]  # "qp", "nullspace", "pink", alternating tick by tick
    levels: dict[str, list[Sample]]  # "qp/k", "nullspace/k" for k = 1..6 levels
    joints: list[tuple[str, int, dict[str, list[Sample]]]]  # (robot, nv, samples by method)
    episode: dict[str, float] | None
    per_level: list[tuple[str, float]]  # (level, median us of its own descent call)


def round_ratios(samples: dict[str, list[Sample]], numerator: str, denominator: str) -> list[float]:
    """Ratio of the two methods' median ticks in each round of the run, in time order."""
    rounds = sorted({sample["round"] for sample in samples[numerator]})
    return [
        stats([x["tick"] for x in samples[numerator] if x["round"] == r])[0]
        / stats([x["tick"] for x in samples[denominator] if x["round"] == r])[0]
        for r in rounds
    ]


def _tick_section(m: Measurements) -> list[str]:
    qp, ns = m.main["qp"], m.main["nullspace"]
    rows = [["wbc qp: tick (kinematics + compute_velocity)", *map(fmt, stats(column(qp, "tick")))]]
    for key in ("kinematics", "assembly", "solve"):
        rows.append([f"  qp {key}", *map(fmt, stats(column(qp, key)))])
    for index, name in enumerate(m.level_names):
        per_level = [sample["levels"][index] for sample in qp]
        rows.append([f"  qp solve level {index + 1} ({name})", *map(fmt, stats(per_level))])
    rows.append(["wbc nullspace (report's method): tick", *map(fmt, stats(column(ns, "tick")))])
    for key in ("kinematics", "assembly", "solve"):
        rows.append([f"  nullspace {key}", *map(fmt, stats(column(ns, key)))])
    rows.append(
        ["pink: Configuration.update + solve_ik (proxqp)", *map(fmt, stats(column(m.main["pink"], "tick")))]
    )  # fmt: skip
    small_qp = stats(column(m.main["small_qp"], "tick"))
    rows.append(["one small QP (warm ProxQP, level 1's size)", *map(fmt, small_qp)])
    lines = table(["figure", "median", "p95"], rows)
    unsolved = sum(not sample["solved"] for sample in qp)
    lines += [
        "",
        "Levels whose optimum is interior are solved together in one compiled pass "
        "(`wbc.solver.tick.solve_tick`) and share its time equally; a level that needs ProxQP is "
        "timed on its own. Each level in a descent call of its own (`bench/per_level.py`, "
        "including one compiled call's overhead each): "
        + ", ".join(f"{name} {fmt(value)}" for name, value in m.per_level)
        + " us.",
        "",
        f"qp ticks not fully solved: {unsolved} of {len(qp)}.",
        "",
    ]
    for other in ("pink", "nullspace"):
        ratios = ", ".join(f"{r:.3f}" for r in round_ratios(m.main, "qp", other))
        lines.append(f"qp / {other} in each fifth of the run, in time order: {ratios}.")
    lines.append("")
    cold = {name: stats(column(samples, "tick")) for name, samples in m.cold.items()}
    lines += [
        "Cold caches: the same three ticks alternating *tick by tick* (each tick runs after the "
        "other two methods' code, as when a controller shares its loop with other work): "
        f"qp {fmt(cold['qp'][0])}, nullspace {fmt(cold['nullspace'][0])}, pink "
        f"{fmt(cold['pink'][0])} us (medians): qp / pink {cold['qp'][0] / cold['pink'][0]:.2f}, "
        f"qp / nullspace {cold['qp'][0] / cold['nullspace'][0]:.2f}.",
        "",
    ]
    return lines


def _levels_section(m: Measurements) -> tuple[list[str], list[float]]:
    rows = []
    previous = None
    increments = []
    for k in range(1, 7):
        qp_k = stats(column(m.levels[f"qp/{k}"], "tick"))
        ns_k = stats(column(m.levels[f"nullspace/{k}"], "tick"))
        increment = "" if previous is None else fmt(qp_k[0] - previous)
        if previous is not None:
            increments.append(qp_k[0] - previous)
        previous = qp_k[0]
        rows.append([str(k), *map(fmt, qp_k), increment, *map(fmt, ns_k)])
    lines = table(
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
    ]
    return lines, increments


def _joints_section(m: Measurements) -> list[str]:
    rows = []
    for name, nv, samples in m.joints:
        q_k, n_k, p_k = (stats(column(samples[k], "tick")) for k in ("qp", "nullspace", "pink"))
        rows.append(
            [name, str(nv), *map(fmt, q_k), *map(fmt, n_k), *map(fmt, p_k),
             f"{q_k[0] / p_k[0]:.2f}"]
        )  # fmt: skip
    return table(
        ["robot", "nv", "qp median", "qp p95", "nullspace median", "nullspace p95",
         "pink median", "pink p95", "qp / pink"],
        rows,
    )  # fmt: skip


def _episode_section(episode: dict[str, float], duration: float, repeats: int) -> list[str]:
    lines = [
        "",
        f"## Episode (report scenario, {duration} s simulated, viewer off; medians of "
        f"{repeats} runs)",
        "",
    ]
    return lines + table(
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


def markdown(
    m: Measurements, targets: dict[str, float], episode_duration: float, episode_repeats: int
) -> str:
    """``bench/results.md``: the tables, the targets met or not, the machine."""
    lines = ["# wbc control-tick benchmark", "", *machine_details()]
    lines += [
        f"- `{m.command}`: {m.ticks} measured ticks per method (scaling: {m.scale_ticks}) after "
        f"{m.warmup} warm-up ticks, dt = {m.dt} s; the methods take turns in blocks of "
        f"{m.block} ticks (each runs as in its own control loop, and load drift hits all "
        "alike); times in microseconds.",
        "",
        "## Full 4-level tick, dual Panda (14 joints)",
        "",
    ]
    lines += _tick_section(m)
    lines += ["## Scaling with the number of levels (dual Panda)", ""]
    level_lines, increments = _levels_section(m)
    lines += level_lines
    lines += ["## Scaling with the number of joints (4 levels)", "", *_joints_section(m)]
    qp_tick = stats(column(m.main["qp"], "tick"))[0]
    ratios = [
        ("full qp tick / pink solve_ik tick", qp_tick / stats(column(m.main["pink"], "tick"))[0],
         targets["vs_pink"]),
        ("full qp tick / null-space tick",
         qp_tick / stats(column(m.main["nullspace"], "tick"))[0], targets["vs_nullspace"]),
        ("largest per-level increment / one small QP",
         max(increments) / stats(column(m.main["small_qp"], "tick"))[0],
         targets["level_vs_small_qp"]),
    ]  # fmt: skip
    lines += ["", "## Targets (ratios of medians, same run)", ""]
    rows = [[name, f"{value:.3f}", f"<= {target}", "yes" if value <= target else "no"]
            for name, value, target in ratios]  # fmt: skip
    if m.episode is not None:
        rtf, target = m.episode["real_time_factor"], targets["real_time_factor"]
        rows.append(
            ["episode real-time factor (report scenario, 500 Hz, viewer off)", f"{rtf:.2f}",
             f">= {target}", "yes" if rtf >= target else "no"]
        )  # fmt: skip
    lines += table(["ratio", "value", "target", "met"], rows)
    if m.episode is not None:
        lines += _episode_section(m.episode, episode_duration, episode_repeats)
    lines += ["", "![scaling](scaling.png)", ""]
    return "\n".join(lines)
