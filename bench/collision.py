"""Bench of the tick with collision avoidance (``python bench/collision.py [--quick]``).

One Panda (example-robot-data, fingers locked: 7 joints), position > orientation > posture on
the hand (gains 20, 20, 10, as in the bounded section), the model's velocity and position
limits, and a hard collision constraint on the pairs (sphere obstacle, arm link 4-7 or hand):
wbc's :class:`~wbc.constraints.CollisionAvoidance` as the top level, pink's
``SelfCollisionBarrier`` on the same pairs, embodik's collision constraint on the same pairs.
The hand's target runs a horizontal circle (radius 10 cm, 4 s a turn), either far from the
sphere (a: pairs never binding) or right over it (b: the hand presses on the sphere most of the
turn). The three methods take turns in blocks of ticks in one process, each closed loop on its
own configuration; medians, p95, p99 in microseconds; the closest distance of each method's run
recomputed with :func:`~wbc.checks.min_pair_distances` on wbc's convex geometry.

What differs between the methods (the same robot, pairs, gains, limits and targets otherwise):

* wbc: strict priorities; the damper ``d' >= -12.5 (d - 1 cm)`` rows only for pairs within
  5 cm (bounding-sphere broad phase, then coal GJK/EPA on convex hulls).
* pink: one weighted QP (position cost 1, orientation 1e-2, posture 1e-4, as in the bounded
  section), so not lexicographic; the barrier ``h' >= -12.5 h``, ``h = d - 1 cm``, is the same
  bound inside 5 cm but has a row for every pair at any distance (coal distances for all pairs
  each update), plus its safe-displacement cost (two gains shown).
* embodik: priorities 0/1/2 with weights 20/20/10 (its weight is the task gain); its own
  collision bound (min distance 1 cm, rows within 5 cm, its recovery and deadband defaults,
  not wbc's damper rate); it loads a URDF, so it gets a copy of the Panda URDF whose collision
  meshes are the same convex hulls (as triangle meshes) and the sphere on a fixed link.
"""

from __future__ import annotations

import re
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

from bench.bounded import Stats, stats  # noqa: E402
from bench.bounded_cases import HAND, ORIENTATION_GAIN, POSITION_GAIN, POSTURE_GAIN  # noqa: E402
from examples.panda_avoid import LINKS, build  # noqa: E402

DT = 0.002
#: The bounded section's start with the base joint turned 0.7 rad: the hand ~20 cm off the sphere.
Q0 = np.array([0.7, -0.4, 0.0, -2.0, 0.0, 1.6, 0.8])
PAIRS = [("obstacle", link) for link in LINKS]
SAFETY, INFLUENCE, XI = 0.01, 0.05, 0.5  # wbc's defaults: d_s, d_i (m), approach speed (m/s)
RATE = XI / (INFLUENCE - SAFETY)  # 12.5 1/s: the damper d' >= -RATE (d - d_s)
RADIUS, PERIOD = 0.10, 4.0
#: The circle's centre per scenario: far from the sphere (centre (0.5, 0, 0.45), r 8 cm), and
#: over it, the hand frame 12 cm above the sphere's centre (its body reaches ~10 cm below).
CENTRES = {"a_not_binding": np.array([0.35, 0.35, 0.65]),
           "b_binding": np.array([0.5, 0.0, 0.57])}  # fmt: skip


def target(scenario: str, tick: int) -> np.ndarray:
    angle = 2.0 * np.pi * tick * DT / PERIOD
    return CENTRES[scenario] + RADIUS * np.array([np.cos(angle), np.sin(angle), 0.0])


def embodik_urdf(folder: Path) -> str:
    """The Panda URDF for embodik: each collision mesh replaced by its convex hull (written as an
    STL beside it, so embodik sees wbc's and pink's surfaces), the sphere on a fixed link."""
    import coal
    import example_robot_data
    from scipy.spatial import ConvexHull

    robot = example_robot_data.load("panda")
    for geometry in robot.collision_model.geometryObjects:
        if not isinstance(geometry.geometry, coal.BVHModelBase):
            continue  # the fingers' primitives: off the pairs anyway
        points = np.asarray(geometry.geometry.vertices())
        hull = ConvexHull(points)
        lines = ["solid hull"]
        for face in hull.simplices:
            a, b, c = points[face]
            normal = np.cross(b - a, c - a)
            if np.dot(normal, a - points[hull.vertices].mean(axis=0)) < 0:
                b, c = c, b
            lines += ["facet normal 0 0 0", " outer loop"]
            lines += [f"  vertex {p[0]:.9g} {p[1]:.9g} {p[2]:.9g}" for p in (a, b, c)]
            lines += [" endloop", "endfacet"]
        (folder / Path(geometry.meshPath).name).write_text("\n".join([*lines, "endsolid hull"]))
    urdf = Path(robot.urdf)  # .../example-robot-data/robots/panda_description/urdf/panda.urdf
    text = urdf.read_text().replace("package://example-robot-data/", f"{urdf.parents[3]}/")
    text = re.sub(r'filename="[^"]*/collision/([^/"]+\.stl)"',
                  lambda m: f'filename="{folder / m[1]}"', text)  # fmt: skip
    missing = [name for name in re.findall(r'filename="([^"]+)"', text) if not Path(name).exists()]
    if missing:
        raise FileNotFoundError(f"embodik's URDF: no hull written for {missing}")
    obstacle = (
        '<link name="obstacle"><collision><geometry><sphere radius="0.08"/></geometry>'
        '</collision></link><joint name="obstacle_joint" type="fixed"><parent link="panda_link0"/>'
        '<child link="obstacle"/><origin xyz="0.5 0 0.45" rpy="0 0 0"/></joint></robot>'
    )
    path = folder / "panda_obstacle.urdf"
    path.write_text(text.replace("</robot>", obstacle))
    return str(path)


class Run:
    """One method's closed loop. ``tick(q, goal)`` sets the target (untimed), times the tick
    (kinematics and solve) and returns the next q and the time; ``step()`` logs q."""

    def __init__(
        self, scenario: str, tick: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, float]]
    ) -> None:
        self.scenario, self.tick, self.q, self.k = scenario, tick, Q0.copy(), 0
        self.log: list[np.ndarray] = []
        self.rows: list[int] = []  # wbc: collision rows per tick
        self.failures = 0  # pink: ticks without a solution

    def step(self) -> float:
        self.q, elapsed = self.tick(self.q, target(self.scenario, self.k))
        self.k += 1
        self.log.append(self.q.copy())
        return elapsed


def make_wbc(scenario: str, model: pin.Model, geometry: pin.GeometryModel) -> Run:
    import wbc
    from wbc.constraints import CollisionAvoidance

    config = wbc.Configuration(model, Q0)
    position = wbc.PositionTask(config, HAND, gain=POSITION_GAIN)
    orientation = wbc.OrientationTask(config, HAND, gain=ORIENTATION_GAIN)
    posture = wbc.PostureTask(config, gain=POSTURE_GAIN)
    avoidance = CollisionAvoidance(model, geometry, PAIRS, SAFETY, INFLUENCE, XI)
    controller = wbc.Controller(config, [avoidance, position, orientation, posture])

    def tick(q: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        position.set_target(goal)
        start = time.perf_counter()
        config.update(q)
        result = controller.compute_velocity(config, DT)
        elapsed = time.perf_counter() - start
        run.rows.append(int(result.problem.layout.inequality_counts[0]))  # the top level's
        return np.asarray(config.integrate(result.q_dot, DT)), elapsed

    run = Run(scenario, tick)
    return run


def with_pairs(geometry: pin.GeometryModel) -> pin.GeometryModel:
    """A copy of ``geometry`` whose collision pairs are :data:`PAIRS`."""
    pairs = geometry.copy()
    pairs.removeAllCollisionPairs()
    for first, second in PAIRS:
        pairs.addCollisionPair(
            pin.CollisionPair(pairs.getGeometryId(first), pairs.getGeometryId(second))
        )
    return pairs


def tight_share(model: pin.Model, geometry: pin.GeometryModel, log: np.ndarray) -> float:
    """Share of the configurations whose closest pair is within 2 mm of ``d_s`` (or closer)."""
    pairs = with_pairs(geometry)
    data, geometry_data = model.createData(), pin.GeometryData(pairs)
    tight = 0
    for q in log:
        pin.updateGeometryPlacements(model, data, pairs, geometry_data, q)
        pin.computeDistances(pairs, geometry_data)
        distances = [result.min_distance for result in geometry_data.distanceResults]
        tight += min(distances) < SAFETY + 0.002
    return tight / len(log)


def make_pink(
    scenario: str, model: pin.Model, geometry: pin.GeometryModel, safe_gain: float = 1.0
) -> Run:
    """``safe_gain``: the barrier's safe-displacement cost gain (pink's default 1 makes the hand
    lag its target by ~4 cm even when no pair is near; below ~0.01 ProxQP fails on binding ticks)."""
    import pink
    from pink.barriers import SelfCollisionBarrier
    from pink.limits import ConfigurationLimit, VelocityLimit
    from pink.tasks import FrameTask, PostureTask

    pairs = with_pairs(geometry)
    configuration = pink.Configuration(model, model.createData(), Q0, collision_model=pairs)
    rotation = configuration.get_transform_frame_to_world(HAND).rotation
    frame = FrameTask(HAND, position_cost=1.0, orientation_cost=1e-2, gain=POSITION_GAIN * DT)
    posture = PostureTask(cost=1e-4, gain=POSTURE_GAIN * DT)
    posture.set_target(Q0)
    limits = [ConfigurationLimit(model), VelocityLimit(model)]
    # h = d - d_min, J dq >= -gain h: wbc's damper inside d_i (and a row for every pair beyond).
    barrier = SelfCollisionBarrier(
        len(PAIRS), gain=RATE, safe_displacement_gain=safe_gain, d_min=SAFETY
    )

    def tick(q: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        frame.set_target(pin.SE3(rotation, goal))
        start = time.perf_counter()
        configuration.update(q)
        try:
            velocity = pink.solve_ik(
                configuration, [frame, posture], DT, solver="proxqp", limits=limits,
                barriers=[barrier], safety_break=False,
            )  # fmt: skip
        except pink.exceptions.NoSolutionFound:
            run.failures += 1
            velocity = np.zeros(model.nv)
        elapsed = time.perf_counter() - start
        return np.asarray(configuration.integrate(velocity, DT)), elapsed

    run = Run(scenario, tick)
    return run


def make_embodik(scenario: str, urdf: str) -> Run:
    import embodik

    robot = embodik.RobotModel(urdf, [f"panda_joint{i}" for i in range(1, 8)])
    solver = embodik.KinematicsSolver(robot)
    solver.dt = DT
    robot.update_configuration(Q0)
    rotation = np.asfortranarray(np.array(robot.get_frame_pose(HAND).rotation))
    tasks = [solver.add_frame_task("position", HAND, embodik.TaskType.FRAME_POSITION),
             solver.add_frame_task("orientation", HAND, embodik.TaskType.FRAME_ORIENTATION),
             solver.add_posture_task("posture")]  # fmt: skip
    for priority, (task, gain) in enumerate(
        zip(tasks, (POSITION_GAIN, ORIENTATION_GAIN, POSTURE_GAIN), strict=True)
    ):
        task.priority, task.weight = priority, gain  # embodik's weight is the task's gain
    tasks[1].set_target_orientation(rotation)
    tasks[2].set_target_configuration(Q0)
    # min_distance = d_s; rows within 5 d_s = d_i (embodik's default activation multiplier).
    solver.configure_collision_constraint(
        SAFETY, [(f"{a}_0", b) for a, b in PAIRS], max_constraints=len(PAIRS)
    )
    solver.set_collision_constraint_activation_multiplier(INFLUENCE / SAFETY)

    def tick(q: np.ndarray, goal: np.ndarray) -> tuple[np.ndarray, float]:
        tasks[0].set_target_position(goal)
        start = time.perf_counter()
        robot.update_configuration(q)
        velocity = np.array(solver.solve_velocity(q).solution)
        elapsed = time.perf_counter() - start
        return q + velocity * DT, elapsed

    return Run(scenario, tick)


def alternate(runs: dict[str, Run], ticks: int, warmup: int, block: int) -> dict[str, Stats]:
    times: dict[str, list[float]] = {name: [] for name in runs}
    done = 0
    while done < ticks + warmup:
        for name, run in runs.items():
            for k in range(done, min(done + block, ticks + warmup)):
                elapsed = run.step()
                if k >= warmup:
                    times[name].append(elapsed)
        done += block
    return {name: stats(values) for name, values in times.items()}


def tracking_error(model: pin.Model, scenario: str, log: list[np.ndarray], warmup: int) -> float:
    """Median distance (m) of the hand to its target over the measured ticks."""
    data, frame = model.createData(), model.getFrameId(HAND)
    errors = []
    for k in range(warmup, len(log)):  # log[k]: the q after tick k, which aimed at target(k)
        pin.framesForwardKinematics(model, data, log[k])
        errors.append(np.linalg.norm(data.oMf[frame].translation - target(scenario, k)))
    return float(np.median(errors))


def measure(ticks: int, warmup: int, block: int = 50) -> list[dict[str, Any]]:
    """Per scenario and method: tick stats, wbc's active rows, the closest distance."""
    from wbc.checks import min_pair_distances

    model, geometry, _ = build()
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory() as folder:
        urdf = embodik_urdf(Path(folder))
        for scenario in CENTRES:
            runs = {"wbc": make_wbc(scenario, model, geometry),
                    "pink": make_pink(scenario, model, geometry),
                    "pink_safe_gain_0.01": make_pink(scenario, model, geometry, 0.01),
                    "embodik": make_embodik(scenario, urdf)}  # fmt: skip
            figures = alternate(runs, ticks, warmup, block)
            for name, run in runs.items():
                log = np.array(run.log[warmup:])  # the measured ticks, as the rows
                closest = min(min_pair_distances(model, geometry, PAIRS, log),
                              key=lambda p: p.distance)  # fmt: skip
                active = np.array(run.rows[warmup:]) if run.rows else None
                error = tracking_error(model, scenario, run.log, warmup)
                tight = tight_share(model, geometry, log)
                row = {"scenario": scenario, "method": name, **figures[name],
                       "closest": closest.distance, "closest_link": closest.second if closest.first == "obstacle" else closest.first,
                       "ratio": figures[name]["median"] / figures["embodik"]["median"],
                       "failures": run.failures, "error": error, "tight": tight}  # fmt: skip
                if active is not None:
                    row["rows_mean"] = float(active.mean())
                    row["rows_share"] = float((active > 0).mean())
                    row["rows_max"] = int(active.max())
                rows.append(row)
    return rows


def report(quick: bool) -> str:
    """The collision section's markdown."""
    ticks, warmup = (1500, 300) if quick else (6000, 300)
    rows = measure(ticks, warmup)
    lines = [
        "## Collision avoidance (`python bench/collision.py" + (" --quick" if quick else "") + "`)",
        "",
        f"Single Panda, {len(PAIRS)} pairs (sphere r 8 cm vs links 4-7 and hand), hand target on "
        f"a 10 cm circle (4 s a turn), {ticks} ticks after {warmup} of warm-up, dt {DT * 1e3:g} "
        "ms, methods alternating in blocks of 50. Closest: min_pair_distances over the method's "
        "logged q (wbc's convex hulls). Tight: share of ticks with the closest pair under "
        "d_s + 2 mm = 12 mm. Hand error: median distance of the hand to its target. Rows: wbc's "
        "collision rows (mean; share of ticks with any; max). Differences between the methods: "
        "see bench/collision.py's docstring.",
        "",
        "| scenario | method | median us | p95 us | p99 us | / embodik | rows | closest mm | "
        "tight | hand error mm |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        active = (
            f"{r['rows_mean']:.2f}; {r['rows_share']:.0%}; {r['rows_max']}"
            if "rows_mean" in r else ""
        )  # fmt: skip
        failed = f" ({r['failures']} ticks no solution)" if r["failures"] else ""
        lines.append(
            f"| {r['scenario']} | {r['method']}{failed} | {r['median']:.1f} | {r['p95']:.1f} | "
            f"{r['p99']:.1f} | {r['ratio']:.2f} | {active} | {r['closest'] * 1e3:.1f} "
            f"({r['closest_link']}) | {r['tight']:.0%} | {r['error'] * 1e3:.1f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    print(report("--quick" in (argv if argv is not None else sys.argv[1:])))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
