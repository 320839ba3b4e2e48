"""MuJoCo's real-time factor over the kinematic one, same throw, one process
(``python bench/mujoco_speed.py [--duration 8] [--pairs 3] [--seed 1]``).

The rally of ``make_throw("random", 9.81, seed)`` with the 3 mm / 100 Hz / 10 ms camera, set to
0.6 m at e = 0.8 (:class:`~experiments.setter.studies.rally_sweep.RallyJob`, the MuJoCo study's job),
``--duration`` s in the kinematic world and in MuJoCo (reflex on), alternating, ``--pairs``
pairs after a 1 s warm-up pair. Printed per pair and as the median: the ratio MuJoCo /
kinematic of the real-time factors, by wall time (the rows' ``wall_time``) and by this
process's CPU time. On a shared machine read the ratios, not the factors.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from experiments.cli import OneLineParser, check_duration, count, natural  # noqa: E402
from experiments.setter.studies.rally_sweep import RallyJob, run_rally_job  # noqa: E402
from experiments.setter.studies.sweep import SetterModels, setter_models  # noqa: E402


def real_time_factors(
    seed: int, sim: str, duration: float, models: SetterModels
) -> tuple[float, float]:
    """The rally's real-time factors (simulated s per wall s, per CPU s) in ``sim``."""
    job = RallyJob(seed, 0.003, 9.81, 0.8, 0.6, 100.0, 0.01, duration, "panda", sim)
    cpu = time.process_time()
    row = run_rally_job(job, models)
    cpu = time.process_time() - cpu
    return row["sim_time"] / row["wall_time"], row["sim_time"] / cpu


def main(argv: list[str] | None = None) -> int:
    parser = OneLineParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=8.0, help="each rally (s)")
    parser.add_argument("--pairs", type=count, default=3, help="kinematic-MuJoCo pairs")
    parser.add_argument("--seed", type=natural, default=1, help="the throw's seed")
    args = parser.parse_args(argv)
    check_duration(parser, args.duration, 0.002)
    models = setter_models()
    for sim in ("kinematic", "mujoco"):  # warm-up: caches, first allocations
        real_time_factors(args.seed, sim, 1.0, models)
    wall, cpu = [], []
    for pair in range(args.pairs):
        kinematic = real_time_factors(args.seed, "kinematic", args.duration, models)
        mujoco = real_time_factors(args.seed, "mujoco", args.duration, models)
        wall.append(mujoco[0] / kinematic[0])
        cpu.append(mujoco[1] / kinematic[1])
        print(f"pair {pair + 1}: MuJoCo / kinematic {wall[-1]:.3f} wall ({cpu[-1]:.3f} CPU)")
    print(
        f"median of {args.pairs}: {statistics.median(wall):.3f} wall "
        f"({statistics.median(cpu):.3f} CPU)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
